//! Streaming exports: `sessions.csv` (one row per participant, the original
//! study's columns first), `steps.csv` (one row per step), `sessions.json`,
//! and a consistent copy of the database. Rows are read on a blocking thread
//! and sent in chunks through a small channel, so memory stays flat however
//! many sessions there are.

use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use kitchen::StepRecord;
use serde::Deserialize;
use serde_json::Value;
use tokio::sync::mpsc;

use crate::app::AppState;
use crate::auth::Researcher;
use crate::error::AppError;
use store::{SessionRow, Snapshot, Store};
use study::codes::ErrorCode;
use study::questionnaire::Questionnaire;

const CHUNK: usize = 64 << 10;

/// The columns of `sessions.csv`: the session's, the questionnaire's items
/// (in its `columns` order), then the rest of the session's; the check's
/// when the questionnaire has one, the sound check's when `sound` (the study
/// has one), the language when `languages` (the study does not run in
/// English only).
pub fn session_columns(q: &Questionnaire, sound: bool, languages: bool) -> Vec<String> {
    use study::questionnaire::{SESSION_COLUMNS_AFTER, SESSION_COLUMNS_BEFORE};
    let mut c: Vec<String> = SESSION_COLUMNS_BEFORE.map(String::from).into();
    c.extend(q.columns().iter().cloned());
    c.extend(SESSION_COLUMNS_AFTER.map(String::from));
    if q.comprehension.is_some() {
        c.extend(study::questionnaire::CHECK_COLUMNS.map(String::from));
    }
    if sound {
        c.extend(study::questionnaire::SOUND_COLUMNS.map(String::from));
    }
    if languages {
        c.push(study::questionnaire::LANGUAGE_COLUMN.to_string());
    }
    c
}

/// [`session_columns`] of `study`.
pub fn study_session_columns(study: &study::Study) -> Vec<String> {
    session_columns(&study.questionnaire, study.has_sound_check(), !study.english_only())
}

/// The columns of `steps.csv`.
pub const STEP_COLUMNS: [&str; 31] = [
    "participant_id",
    "session",
    "condition",
    "step",
    "time_ms",
    "input",
    "human_move",
    "robot_move",
    "human_x",
    "human_y",
    "human_reach",
    "robot_state",
    "robot_x",
    "robot_y",
    "robot_reach",
    "valuation",
    "dfa",
    "advice",
    "advice_forbidden",
    "advice_encouraged",
    "advice_text",
    "followed",
    "collision",
    "violation",
    "reset",
    "human_inventory",
    "robot_inventory",
    "human_burgers",
    "robot_burgers",
    "state_hash",
    "pilot",
];

/// A stored answer as a CSV cell: text as it is, a list's values joined by `;`.
fn answer_cell(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Array(xs) => xs.iter().map(answer_cell).collect::<Vec<_>>().join(";"),
        v => v.to_string(),
    }
}

/// One `sessions.csv` row.
pub fn session_record(state: &AppState, row: &SessionRow, abandoned_before_ms: i64) -> Vec<String> {
    let p = &row.progress;
    // A step is stored; or, for a room's participant (no lines of its own), the room's clock started.
    let game = row.stored > 1 || (row.stored == 0 && row.started_ms.is_some());
    let num = |v: u32| if game { v.to_string() } else { String::new() };
    let answers: serde_json::Map<String, Value> =
        row.answers.as_deref().and_then(|a| serde_json::from_str(a).ok()).unwrap_or_default();
    let mut out = vec![
        row.participant_id.clone(),
        row.condition.study_name().to_string(),
        num(p.steps),
        num(p.violations),
        num(p.human_burgers),
        num(p.robot_burgers),
    ];
    let q = &state.study.questionnaire;
    for c in q.columns() {
        let item = q.item(c).expect("every column is an item");
        let cell = match answers.get(c) {
            None => String::new(),
            Some(v) => match item.passes(v, state.study.attention_minutes()) {
                Some(pass) => if pass { "True" } else { "False" }.to_string(),
                None => answer_cell(v),
            },
        };
        out.push(cell);
    }
    let minutes = q.minutes_item().and_then(|i| answers.get(&i.id));
    out.extend([
        minutes.map_or_else(String::new, |v| v.to_string()),
        row.condition.name().to_string(),
        row.status(abandoned_before_ms).to_string(),
        row.seed.to_string(),
        row.session.clone(),
        row.platform_study_id.clone().unwrap_or_default(),
        row.platform_session_id.clone().unwrap_or_default(),
        row.created_iso8601(),
        row.finished_iso8601(),
        row.finished_ms.map(|f| ((f - row.created_ms) / 1000).to_string()).unwrap_or_default(),
        row.stored.to_string(),
        num(p.collisions),
        num(p.advice_shown),
        num(p.advice_followed),
        p.duration_ms.map(|d| d.to_string()).unwrap_or_default(),
        if game { p.pauses.to_string() } else { String::new() },
        // A sum of millisecond times: shown to the microsecond, without float noise.
        if game { ((p.paused_ms * 1000.0).round() / 1000.0).to_string() } else { String::new() },
        row.user_agent.clone(),
        if row.pilot { "True" } else { "False" }.to_string(),
    ]);
    if q.comprehension.is_some() {
        let c = row.check.as_ref();
        out.extend([
            c.map_or_else(|| "0".into(), |c| c.tries.to_string()),
            yes_no(c.and_then(|c| c.passed)),
            c.map_or_else(String::new, |c| c.first_right.to_string()),
        ]);
    }
    if state.study.has_sound_check() {
        let c = row.sound.as_ref();
        // The last try's audio state, from the tries kept.
        let audio = c
            .and_then(|c| serde_json::from_str::<Vec<serde_json::Value>>(&c.tries_json).ok())
            .and_then(|t| t.last().and_then(|l| l["audio"].as_str().map(String::from)))
            .unwrap_or_default();
        out.extend([c.map_or_else(|| "0".into(), |c| c.tries.to_string()), yes_no(c.and_then(|c| c.heard)), audio]);
    }
    if !state.study.english_only() {
        out.push(row.language.code().to_string());
    }
    out
}

/// A check's outcome as sessions.csv writes it: `True`, `False`, or empty
/// while it is still being tried.
fn yes_no(v: Option<bool>) -> String {
    match v {
        Some(true) => "True".into(),
        Some(false) => "False".into(),
        None => String::new(),
    }
}

pub(crate) fn stream(
    store: Store,
    content_type: &'static str,
    filename: &str,
    produce: impl FnOnce(&Snapshot<'_>, &mut dyn FnMut(&[u8]) -> bool) -> Result<(), store::StoreError> + Send + 'static,
) -> Response {
    let (tx, rx) = mpsc::channel::<Result<Bytes, std::io::Error>>(4);
    tokio::spawn(async move {
        let tx2 = tx.clone();
        let r = store
            .snapshot(move |db| {
                let mut buf: Vec<u8> = Vec::with_capacity(CHUNK * 2);
                let mut open = true;
                let mut sink = |b: &[u8]| {
                    buf.extend_from_slice(b);
                    if buf.len() >= CHUNK {
                        open = tx2.blocking_send(Ok(Bytes::from(std::mem::take(&mut buf)))).is_ok();
                    }
                    open
                };
                produce(db, &mut sink)?;
                if !buf.is_empty() {
                    let _ = tx2.blocking_send(Ok(Bytes::from(buf)));
                }
                Ok(())
            })
            .await;
        if let Err(e) = r {
            tracing::error!("export failed: {e}");
            let _ = tx.send(Err(std::io::Error::other("export failed"))).await;
        }
    });
    let body = body_of(rx);
    (
        [
            (header::CONTENT_TYPE, content_type.to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"{filename}\"")),
        ],
        body,
    )
        .into_response()
}

/// A response body that streams what arrives on `rx`.
fn body_of(rx: mpsc::Receiver<Result<Bytes, std::io::Error>>) -> Body {
    Body::from_stream(futures_util::stream::unfold(rx, |mut rx| async move { rx.recv().await.map(|item| (item, rx)) }))
}

pub(crate) fn csv_line(cells: &[String]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(cells).expect("in-memory CSV");
    w.into_inner().expect("in-memory CSV")
}

/// `GET /api/export/sessions.csv`.
pub async fn sessions_csv(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let st = Arc::clone(&state);
    let cutoff = state.study.abandoned_before(study::ids::now_ms());
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "sessions.csv", move |db, sink| {
        let cols: Vec<String> = study_session_columns(&st.study);
        if !sink(&csv_line(&cols)) {
            return Ok(());
        }
        db.for_each_session(&st.study.id, |row| sink(&csv_line(&session_record(&st, &row, cutoff))))
    }))
}

/// A pose's cells (x, y, what it reaches into) in the kitchen `layout` of its session.
pub(crate) fn pose_cells(layout: &layout::Layout, pose: &layout::Pose) -> [String; 3] {
    let reach = match pose.reach {
        None => String::new(),
        Some(layout::Target::Plate) => "plate".into(),
        Some(layout::Target::Tray(t)) => {
            layout.trays.get(t.0 as usize).map_or_else(|| format!("tray {}", t.0), |t| t.ingredient.clone())
        }
    };
    [pose.pos.x.to_string(), pose.pos.y.to_string(), reach]
}

pub(crate) fn name_of<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(Value::String(s)) => s,
        Ok(Value::Object(m)) => m.iter().map(|(k, v)| format!("{k}-{}", v.as_str().unwrap_or(""))).collect(),
        Ok(other) => other.to_string(),
        Err(_) => String::new(),
    }
}

/// The `advice`, `advice_forbidden`, `advice_encouraged` and `advice_text` cells of one advice.
pub(crate) fn advice_cells(a: &kitchen::Advice) -> [String; 4] {
    match a {
        kitchen::Advice::None => ["none".to_string(), String::new(), String::new(), String::new()],
        kitchen::Advice::LeastLimiting { forbidden, encouraged } => {
            ["least-limiting".to_string(), forbidden.join(";"), encouraged.join(";"), String::new()]
        }
        kitchen::Advice::NextMove { human_move } => {
            [format!("next-move:{}", name_of(human_move)), String::new(), String::new(), String::new()]
        }
        kitchen::Advice::Text { forbidden, encouraged, sentence } => {
            ["text".to_string(), forbidden.join(";"), encouraged.join(";"), sentence.clone()]
        }
        kitchen::Advice::Light { forbidden, encouraged } => {
            ["light".to_string(), forbidden.join(";"), encouraged.join(";"), String::new()]
        }
        // What was heard: the warned trays as forbidden, the called ones as encouraged.
        kitchen::Advice::Sound { warn, call } => ["sound".to_string(), warn.join(";"), call.join(";"), String::new()],
    }
}

/// One `steps.csv` row of a step record.
pub fn step_record(
    layout: &layout::Layout,
    pid: &str,
    session: &str,
    condition: &str,
    pilot: bool,
    r: &StepRecord,
) -> Vec<String> {
    let b = |v: bool| if v { "True" } else { "False" }.to_string();
    let [hx, hy, hr] = pose_cells(layout, &r.human);
    let [rx, ry, rr] = pose_cells(layout, &r.robot_pose);
    let [advice, forbidden, encouraged, text] = advice_cells(&r.advice);
    vec![
        pid.to_string(),
        session.to_string(),
        condition.to_string(),
        r.index.to_string(),
        r.time_ms.map(|t| t.to_string()).unwrap_or_default(),
        name_of(&r.input),
        name_of(&r.human_move),
        r.robot_move.clone(),
        hx,
        hy,
        hr,
        r.robot.0.to_string(),
        rx,
        ry,
        rr,
        r.valuation.join(";"),
        r.dfa.map(|q| q.to_string()).unwrap_or_default(),
        advice,
        forbidden,
        encouraged,
        text,
        r.followed.map(b).unwrap_or_default(),
        b(r.collision),
        b(r.violation),
        b(r.reset),
        r.human_inventory.join(";"),
        r.robot_inventory.join(";"),
        r.human_burgers.to_string(),
        r.robot_burgers.to_string(),
        r.state_hash.clone(),
        b(pilot),
    ]
}

/// `GET /api/export/bonuses.csv`: the study file's `[bonus]` rule applied to
/// every finished, non-pilot participant, one `participant_id,amount` line
/// each (two decimals, no header, amounts of 0 left out), in the order the
/// sessions were created: the list Prolific's bulk bonus payment takes.
/// 404 `not_found` when the study has no bonus rule.
pub async fn bonuses_csv(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let Some(rule) = state.study.bonus else {
        return Err(AppError::new(ErrorCode::NotFound, "the study file has no [bonus] rule"));
    };
    let st = Arc::clone(&state);
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "bonuses.csv", move |db, sink| {
        db.for_each_session(&st.study.id, |row| {
            if row.finished_ms.is_none() || row.pilot {
                return true;
            }
            let cents = rule.cents(row.progress.human_burgers, row.check.as_ref().map_or(0, |c| c.first_right));
            if cents == 0 {
                return true;
            }
            sink(&csv_line(&[row.participant_id.clone(), study::BonusRule::amount(cents)]))
        })
    }))
}

/// The columns of `declines.csv`.
pub const DECLINE_COLUMNS: [&str; 7] =
    ["participant_id", "study_id", "session_id", "declined", "completion_code", "pilot", "user_agent"];

/// `GET /api/export/declines.csv`: every participant who declined consent,
/// in the order they came (no session was made for them).
pub async fn declines_csv(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let st = Arc::clone(&state);
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "declines.csv", move |db, sink| {
        let cols: Vec<String> = DECLINE_COLUMNS.iter().map(|s| s.to_string()).collect();
        if !sink(&csv_line(&cols)) {
            return Ok(());
        }
        for d in db.declines(&st.study.id)? {
            let line = [
                d.participant_id,
                d.platform_study_id.unwrap_or_default(),
                d.platform_session_id.unwrap_or_default(),
                study::rows::iso8601(d.created_ms),
                d.completion_code.unwrap_or_default(),
                if d.pilot { "True" } else { "False" }.to_string(),
                d.user_agent,
            ];
            if !sink(&csv_line(&line)) {
                break;
            }
        }
        Ok(())
    }))
}

/// `GET /api/export/questionnaire.toml`: the study's questionnaire file
/// (the paper's unless the study file names one), for `adviser analyze
/// --questionnaire` and the record of what participants were asked.
pub async fn questionnaire_toml(_: Researcher, State(state): State<Arc<AppState>>) -> Response {
    (
        [
            (header::CONTENT_TYPE, "application/toml; charset=utf-8".to_string()),
            (header::CONTENT_DISPOSITION, "attachment; filename=\"questionnaire.toml\"".to_string()),
        ],
        state.study.questionnaire.source.clone(),
    )
        .into_response()
}

/// `GET /api/export/steps.csv`: each step's trays named by its session's
/// scenario version.
pub async fn steps_csv(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let st = Arc::clone(&state);
    let layouts = version_kitchens(&state).await?;
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "steps.csv", move |db, sink| {
        let cols: Vec<String> = STEP_COLUMNS.iter().map(|s| s.to_string()).collect();
        if !sink(&csv_line(&cols)) {
            return Ok(());
        }
        // Each session's tables, read first (a row per session, not per line).
        let mut hash_of = std::collections::HashMap::new();
        db.for_each_session(&st.study.id, |row| {
            hash_of.insert(row.session, row.tables_hash);
            true
        })?;
        let current = st.versions.current();
        let layout_of = |session: &str| {
            hash_of.get(session).and_then(|h| layouts.get(h)).map_or(current.kitchen().layout(), |k| k.layout())
        };
        db.for_each_line(&st.study.id, |l| {
            if l.n == 0 || kitchen::EventLine::from_line(l.text).is_some() {
                return true;
            }
            match serde_json::from_str::<StepRecord>(l.text) {
                Ok(r) => sink(&csv_line(&step_record(
                    layout_of(l.session),
                    l.participant_id,
                    l.session,
                    l.condition,
                    l.pilot,
                    &r,
                ))),
                Err(_) => true,
            }
        })
    }))
}

/// Kitchens by tables hash.
pub(crate) type Kitchens = std::collections::HashMap<String, Arc<kitchen::Kitchen>>;

/// The kitchen of every stored version of the study's scenario, by tables hash.
pub(crate) async fn version_kitchens(state: &AppState) -> Result<Kitchens, AppError> {
    let all = state.versions.all(&state.store).await?;
    Ok(all.iter().map(|v| (v.hash().to_string(), Arc::clone(v.kitchen()))).collect())
}

/// Query of `sessions.json`.
#[derive(Deserialize)]
pub struct JsonQuery {
    /// Include every session's log lines.
    log: Option<bool>,
}

/// `GET /api/export/sessions.json` (`?log=true` adds each session's log lines).
pub async fn sessions_json(
    State(state): State<Arc<AppState>>,
    Query(q): Query<JsonQuery>,
    _: Researcher,
) -> Result<Response, AppError> {
    let st = Arc::clone(&state);
    let with_log = q.log.unwrap_or(false);
    let cutoff = state.study.abandoned_before(study::ids::now_ms());
    Ok(stream(state.store.clone(), "application/json", "sessions.json", move |db, sink| {
        let cols = study_session_columns(&st.study);
        let mut first = true;
        if !sink(b"[") {
            return Ok(());
        }
        let mut err = None;
        db.for_each_session(&st.study.id, |row| {
            let cells = session_record(&st, &row, cutoff);
            let mut obj = serde_json::Map::new();
            for (c, v) in cols.iter().zip(cells) {
                obj.insert(c.to_string(), Value::String(v));
            }
            // Typed values where the CSV has text.
            obj.insert("seed".into(), row.seed.into());
            obj.insert("stored_lines".into(), row.stored.into());
            obj.insert(
                "answers".into(),
                row.answers.as_deref().and_then(|a| serde_json::from_str(a).ok()).unwrap_or(Value::Null),
            );
            if let Some(c) = &row.check {
                obj.insert("check_answers".into(), serde_json::from_str(&c.answers).unwrap_or(Value::Null));
            }
            if with_log {
                match db.log_lines(row.id) {
                    Ok(l) => {
                        obj.insert("log".into(), l.into());
                    }
                    Err(e) => {
                        err = Some(e);
                        return false;
                    }
                }
            }
            let mut text = if first { String::from("\n") } else { String::from(",\n") };
            first = false;
            text.push_str(&serde_json::to_string(&Value::Object(obj)).expect("JSON"));
            sink(text.as_bytes())
        })?;
        if let Some(e) = err {
            return Err(e);
        }
        sink(b"\n]\n");
        Ok(())
    }))
}

/// `GET /api/export/study.sqlite`: a portable SQLite copy of the study's
/// database, taken while the study runs (SQLite's online backup, or every
/// row of PostgreSQL copied into a new SQLite file).
pub async fn sqlite(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let dir = state.store.path().and_then(|p| p.parent()).map_or_else(|| state.data.clone(), |p| p.to_path_buf());
    let dest = dir.join(format!(".backup-{}.sqlite", study::ids::random_hex(8)));
    if let Err(e) = state.store.sqlite_copy(dest.clone()).await {
        let _ = std::fs::remove_file(&dest);
        return Err(e.into());
    }
    let (tx, rx) = mpsc::channel::<Result<Bytes, std::io::Error>>(4);
    tokio::task::spawn_blocking(move || {
        use std::io::Read;
        let run = || -> std::io::Result<()> {
            let mut f = std::fs::File::open(&dest)?;
            // The copy is unlinked at once; the open handle keeps it readable.
            let _ = std::fs::remove_file(&dest);
            loop {
                let mut buf = vec![0u8; CHUNK];
                let n = f.read(&mut buf)?;
                if n == 0 {
                    return Ok(());
                }
                buf.truncate(n);
                if tx.blocking_send(Ok(Bytes::from(buf))).is_err() {
                    return Ok(());
                }
            }
        };
        if let Err(e) = run() {
            tracing::error!("database copy failed: {e}");
            let _ = tx.blocking_send(Err(e));
        }
        let _ = std::fs::remove_file(&dest);
    });
    let body = body_of(rx);
    Ok((
        [
            (header::CONTENT_TYPE, "application/vnd.sqlite3".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"{}.sqlite\"", state.study.id)),
        ],
        body,
    )
        .into_response())
}

#[cfg(test)]
mod column_tests {
    use super::*;

    /// No questionnaire item can take a column the export writes itself.
    #[test]
    fn the_session_columns_that_are_no_item_are_reserved_for_items() {
        let q = Questionnaire::paper();
        for c in session_columns(&q, true, true).iter().filter(|c| !q.columns().contains(c)) {
            assert!(study::questionnaire::is_reserved_column(c), "{c}");
        }
        assert!(!study::questionnaire::is_reserved_column("Age"));
    }

    /// With the paper's questionnaire, sessions.csv has the columns it had
    /// when the questionnaire was compiled in, in the same order.
    #[test]
    fn the_paper_questionnaire_keeps_the_sessions_csv_header() {
        let want = "participant_id,adviser_mode,steps_taken,safety_violated,human_burgers,robot_burgers,\
                    attention_check,AgitatedCalm,AnxiousRelaxed,FoolishSensible,IgnorantKnowledgeable,\
                    IncompetentCompetent,IncompliantCompliant,IrresponsibleResponsible,UnpredictablePredictable,\
                    QuiescentSurprised,UnrestrictiveRestrictive,UnintelligentIntelligent,Age,Gender,Fluency,\
                    VideoGameHabit,comments,attention_minutes,condition,status,seed,session,study_id,session_id,\
                    started,finished,WorkTimeInSeconds,stored_lines,collisions,advice_shown,advice_followed,\
                    duration_ms,pauses,paused_ms,user_agent,pilot";
        assert_eq!(session_columns(&Questionnaire::paper(), false, false).join(","), want);
    }
}
