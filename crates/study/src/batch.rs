//! The check of a log batch, as pure functions of the stored row, the
//! replayed state and the sent lines (no HTTP, no storage): where the batch
//! may start, whether it agrees with the held lines, whether the log is still
//! open, and every new line re-simulated by replay before it may be stored.

use std::sync::Arc;

use kitchen::{EventCheck, EventLine, Kitchen, LogHeader, Options, Session};
use serde_json::json;

use crate::codes::ErrorCode;
use crate::rows::SessionRow;

/// The most bytes one log line may have.
pub const MAX_LINE: usize = 64 << 10;

/// Why a batch is refused: a stable code (with its HTTP status), a message
/// for people and the fields the answer's body carries (`line`, `stored`,
/// `field`, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct Refusal {
    /// The stable code.
    pub code: ErrorCode,
    /// For people.
    pub message: String,
    /// Extra body fields (`null` if none).
    pub details: serde_json::Value,
}

impl Refusal {
    /// A refusal without details.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Refusal {
        Refusal { code, message: message.into(), details: serde_json::Value::Null }
    }

    /// With extra body fields.
    pub fn with(mut self, details: serde_json::Value) -> Refusal {
        self.details = details;
        self
    }
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}

impl std::error::Error for Refusal {}

/// What the checks need of the study.
#[derive(Clone, Debug)]
pub struct Rules<'a> {
    /// The study's kitchen.
    pub kitchen: &'a Arc<Kitchen>,
    /// The session options every log must have.
    pub options: Options,
    /// The study's session length (for messages).
    pub duration_s: u32,
}

/// The replayed state after a prefix of a log.
#[derive(Clone, Debug, Default)]
pub struct Replayed {
    /// The session after the last step (once the header is checked).
    pub session: Option<Session>,
    /// Pauses, times and the end line.
    pub events: EventCheck,
    /// The end line's duration, when the checked lines hold it.
    pub end_ms: Option<f64>,
}

/// A batch may start at a stored line or right after the last one: 409 `gap`
/// otherwise.
pub fn check_start(from: u32, stored: u32) -> Result<(), Refusal> {
    if from > stored {
        return Err(Refusal::new(
            ErrorCode::Gap,
            format!("the batch starts at line {from} but the server holds {stored} lines"),
        )
        .with(json!({ "stored": stored })));
    }
    Ok(())
}

/// The sent lines that overlap the stored ones (`held`, from line `from` on)
/// must be identical: 409 `conflict` at the first that differs.
pub fn check_overlap(from: u32, stored: u32, held: &[String], sent: &[String]) -> Result<(), Refusal> {
    for (i, (a, b)) in held.iter().zip(sent).enumerate() {
        if a != b {
            let n = from + i as u32;
            return Err(Refusal::new(ErrorCode::Conflict, format!("line {n} differs from the line the server holds"))
                .with(json!({ "line": n, "stored": stored })));
        }
    }
    Ok(())
}

/// New lines go only to an open log: 409 `finished`, `log_complete` or
/// `tables_changed` (the server's tables hash is `tables_hash`).
pub fn check_open(row: &SessionRow, tables_hash: &str) -> Result<(), Refusal> {
    let stored = row.stored;
    if row.finished_ms.is_some() {
        return Err(Refusal::new(ErrorCode::Finished, "the session is finished; its log is closed")
            .with(json!({ "stored": stored })));
    }
    if row.ended {
        return Err(Refusal::new(ErrorCode::LogComplete, "the log's end line is stored already")
            .with(json!({ "stored": stored })));
    }
    if row.tables_hash != tables_hash {
        return Err(Refusal::new(
            ErrorCode::TablesChanged,
            "the server's tables changed since this session started; it cannot go on",
        ));
    }
    Ok(())
}

/// 422 `malformed_line`: the record is right but not written as its
/// canonical line (the store keeps exactly one JSON line per record).
fn not_canonical(line: u32, what: &str) -> Refusal {
    Refusal::new(
        ErrorCode::MalformedLine,
        format!("line {line}: {what} is not in its canonical form (one line, as the kitchen serializes it)"),
    )
    .with(json!({ "line": line, "canonical": false }))
}

fn mismatch(line: u32, field: &str, message: String) -> Refusal {
    Refusal::new(ErrorCode::ReplayMismatch, format!("line {line}: {message}"))
        .with(json!({ "line": line, "field": field }))
}

fn header_mismatch(field: &str, logged: impl std::fmt::Display, want: impl std::fmt::Display) -> Refusal {
    Refusal::new(
        ErrorCode::HeaderMismatch,
        format!("line 0: the header's `{field}` is {logged}, the session's is {want}"),
    )
    .with(json!({ "line": 0, "field": field }))
}

/// Line 0 must be a log header that matches the session's row and the
/// study's options.
pub fn check_header(rules: &Rules<'_>, row: &SessionRow, text: &str) -> Result<LogHeader, Refusal> {
    let h: LogHeader = serde_json::from_str(text).map_err(|e| {
        Refusal::new(ErrorCode::MalformedLine, format!("line 0: not a log header: {e}")).with(json!({ "line": 0 }))
    })?;
    let show = |o: &Option<String>| o.as_deref().map_or_else(|| "absent".to_string(), |s| format!("\"{s}\""));
    if h.format != kitchen::LOG_FORMAT || h.version != kitchen::LOG_VERSION {
        return Err(header_mismatch("version", format!("{} {}", h.format, h.version), kitchen::LOG_VERSION));
    }
    if h.scenario != row.scenario {
        return Err(header_mismatch("scenario", &h.scenario, &row.scenario));
    }
    if h.tables_hash != row.tables_hash {
        return Err(header_mismatch("tables_hash", &h.tables_hash, &row.tables_hash));
    }
    if h.condition != row.condition {
        return Err(header_mismatch("condition", h.condition, row.condition));
    }
    if h.seed != row.seed {
        return Err(header_mismatch("seed", h.seed, row.seed));
    }
    if h.participant_id != row.participant_id {
        return Err(header_mismatch("participant_id", &h.participant_id, &row.participant_id));
    }
    if h.study_id != row.platform_study_id {
        return Err(header_mismatch("study_id", show(&h.study_id), show(&row.platform_study_id)));
    }
    if h.session_id != row.platform_session_id {
        return Err(header_mismatch("session_id", show(&h.session_id), show(&row.platform_session_id)));
    }
    if h.options != rules.options {
        return Err(header_mismatch(
            "options",
            serde_json::to_string(&h.options).unwrap_or_default(),
            serde_json::to_string(&rules.options).unwrap_or_default(),
        ));
    }
    Ok(h)
}

/// Checks `new`, the lines from line `stored` on, by replay from `state`
/// (the replay of the stored lines); returns the state after them. The
/// first refused line ends the check (422 `malformed_line`,
/// `header_mismatch` or `replay_mismatch`, with its line number). Every
/// line must be its record's canonical serialization: a stored log is
/// always JSON lines that every reader (and `adviser replay`) can read.
pub fn check_new_lines(
    rules: &Rules<'_>,
    row: &SessionRow,
    mut state: Replayed,
    stored: u32,
    new: &[String],
) -> Result<Replayed, Refusal> {
    let max_steps = rules.options.max_steps();
    for (i, text) in new.iter().enumerate() {
        let n = stored + i as u32;
        if text.len() > MAX_LINE {
            return Err(Refusal::new(ErrorCode::MalformedLine, format!("line {n} is over {MAX_LINE} bytes"))
                .with(json!({ "line": n })));
        }
        if n == 0 {
            let h = check_header(rules, row, text)?;
            if serde_json::to_string(&h).ok().as_deref() != Some(text.as_str()) {
                return Err(not_canonical(n, "the log header"));
            }
            state.session = Some(Session::new(Arc::clone(rules.kitchen), h.condition, h.seed, h.options));
            continue;
        }
        let Some(sess) = state.session.as_mut() else {
            return Err(mismatch(n, "header", "no log header before this line".into()));
        };
        let steps = sess.state().counters.steps;
        if let Some(e) = EventLine::from_line(text) {
            let field = match &e {
                Ok(EventLine::Pause { .. }) => "pause",
                Ok(EventLine::Resume { .. }) => "resume",
                _ => "end",
            };
            let e = e.map_err(|m| mismatch(n, field, format!("not a {field} line: {m}")))?;
            if e.to_line() != *text {
                return Err(not_canonical(n, &format!("the {field} line")));
            }
            state.events.event(&e, steps).map_err(|m| mismatch(n, field, m))?;
            if let EventLine::End(end) = e {
                state.end_ms = Some(end.duration_ms);
            }
            continue;
        }
        if state.events.ended {
            return Err(mismatch(n, "end", "a line after the end line".into()));
        }
        if steps >= max_steps {
            return Err(mismatch(
                n,
                "index",
                format!("a session of {} s has at most {max_steps} steps", rules.duration_s),
            ));
        }
        let t = kitchen::check_canonical_step_line(sess, steps, text).map_err(|e| match e {
            kitchen::LogError::Divergence { field, expected, found, .. } => Refusal::new(
                ErrorCode::ReplayMismatch,
                format!("line {n}: `{field}` differs: the log says {expected}, the replay gives {found}"),
            )
            .with(json!({ "line": n, "field": field, "logged": expected, "replayed": found })),
            kitchen::LogError::Malformed { message, .. } => {
                Refusal::new(ErrorCode::MalformedLine, format!("line {n}: {message}")).with(json!({ "line": n }))
            }
            other => mismatch(n, "record", other.to_string()),
        })?;
        state.events.step(t).map_err(|m| mismatch(n, "time_ms", m))?;
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use kitchen::{BotKind, Condition};

    use crate::rows::Progress;

    fn kitchen() -> Arc<Kitchen> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenarios/burger-study.toml");
        let src = std::fs::read_to_string(path).unwrap();
        let scenario = layout::parse_scenario(&src).unwrap();
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
        Arc::new(Kitchen::new(tables).unwrap())
    }

    /// A session row and a simulated log of `steps` steps that belongs to it.
    fn fixture(k: &Arc<Kitchen>, steps: u32) -> (SessionRow, Vec<String>, Options) {
        let options = Options { duration_s: 120, ..Options::default() };
        let log = kitchen::simulate(k, Condition::LeastLimiting, BotKind::Compliant, 7, "p1", steps, options);
        let row = SessionRow {
            id: 1,
            session: "0".repeat(32),
            study: "s".into(),
            participant_id: "p1".into(),
            platform_study_id: None,
            platform_session_id: None,
            condition: Condition::LeastLimiting,
            seed: 7,
            scenario: k.tables().scenario.id.clone(),
            tables_hash: k.tables().content_hash.clone(),
            duration_s: 120,
            user_agent: String::new(),
            created_ms: 0,
            last_seen_ms: 0,
            stored: 0,
            ended: false,
            progress: Progress::default(),
            answers: None,
            answers_ms: None,
            finished_ms: None,
            completion_code: None,
            pilot: false,
            started_ms: None,
            ended_ms: None,
            outcome: None,
            outcome_ms: None,
            check: None,
            sound: None,
            language: Default::default(),
        };
        let lines = log.to_jsonl().lines().map(str::to_string).collect();
        (row, lines, options)
    }

    fn code(r: Result<Replayed, Refusal>) -> &'static str {
        r.err().map_or("ok", |e| e.code.as_str())
    }

    #[test]
    fn a_simulated_log_passes_whole_and_in_batches() {
        let k = kitchen();
        let (row, lines, options) = fixture(&k, 30);
        let rules = Rules { kitchen: &k, options, duration_s: 120 };
        let whole = check_new_lines(&rules, &row, Replayed::default(), 0, &lines).unwrap();
        assert!(whole.events.ended);
        assert_eq!(whole.session.as_ref().unwrap().state().counters.steps, 30);
        assert!(whole.end_ms.is_some());
        // The same lines in batches of 7, each from the state the last one left.
        let mut state = Replayed::default();
        for (i, chunk) in lines.chunks(7).enumerate() {
            state = check_new_lines(&rules, &row, state, (i * 7) as u32, chunk).unwrap();
        }
        assert_eq!(state.session.unwrap().state(), whole.session.unwrap().state());
    }

    /// Regression: a pretty-printed step line (the same record, only
    /// whitespace differs) was stored verbatim, line breaks included.
    #[test]
    fn pretty_printed_lines_are_refused_not_stored() {
        let k = kitchen();
        let (row, lines, options) = fixture(&k, 5);
        let rules = Rules { kitchen: &k, options, duration_s: 120 };
        for n in [0, 3, lines.len() - 1] {
            let mut bad = lines.clone();
            let v: serde_json::Value = serde_json::from_str(&bad[n]).unwrap();
            bad[n] = serde_json::to_string_pretty(&v).unwrap();
            assert!(bad[n].contains('\n'));
            let e = check_new_lines(&rules, &row, Replayed::default(), 0, &bad).unwrap_err();
            assert_eq!(e.code, ErrorCode::MalformedLine, "line {n}: {}", e.message);
            assert_eq!(e.details["line"], n);
            // The header and a step are read and found not canonical; a
            // pretty-printed end line is not even an end line.
            assert!(n == lines.len() - 1 || e.message.contains("canonical"), "{}", e.message);
        }
    }

    #[test]
    fn a_changed_step_is_a_replay_mismatch_and_a_foreign_header_a_header_mismatch() {
        let k = kitchen();
        let (row, lines, options) = fixture(&k, 5);
        let rules = Rules { kitchen: &k, options, duration_s: 120 };
        let mut bad = lines.clone();
        bad[2] = bad[2].replace("\"collision\":false", "\"collision\":true");
        assert_eq!(code(check_new_lines(&rules, &row, Replayed::default(), 0, &bad)), "replay_mismatch");
        let other = SessionRow { seed: 8, ..row.clone() };
        assert_eq!(code(check_new_lines(&rules, &other, Replayed::default(), 0, &lines)), "header_mismatch");
        // A line after the end line.
        let mut after = lines.clone();
        after.push(lines[1].clone());
        assert_eq!(code(check_new_lines(&rules, &row, Replayed::default(), 0, &after)), "replay_mismatch");
    }

    #[test]
    fn where_a_batch_may_start_and_what_it_may_repeat() {
        assert!(check_start(3, 3).is_ok());
        assert!(check_start(0, 3).is_ok());
        let gap = check_start(4, 3).unwrap_err();
        assert_eq!((gap.code, gap.details["stored"].as_u64()), (ErrorCode::Gap, Some(3)));
        let held = ["a".to_string(), "b".to_string()];
        assert!(check_overlap(1, 3, &held, &["a".into(), "b".into(), "c".into()]).is_ok());
        let e = check_overlap(1, 3, &held, &["a".into(), "x".into()]).unwrap_err();
        assert_eq!((e.code, e.details["line"].as_u64()), (ErrorCode::Conflict, Some(2)));
    }

    #[test]
    fn only_an_open_log_takes_lines() {
        let k = kitchen();
        let (row, _, _) = fixture(&k, 1);
        let hash = row.tables_hash.clone();
        assert!(check_open(&row, &hash).is_ok());
        let finished = SessionRow { finished_ms: Some(1), ..row.clone() };
        assert_eq!(check_open(&finished, &hash).unwrap_err().code, ErrorCode::Finished);
        let ended = SessionRow { ended: true, ..row.clone() };
        assert_eq!(check_open(&ended, &hash).unwrap_err().code, ErrorCode::LogComplete);
        assert_eq!(check_open(&row, "other").unwrap_err().code, ErrorCode::TablesChanged);
    }
}
