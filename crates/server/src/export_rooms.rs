//! The exports of rooms (studies with several humans per game):
//! `rooms.csv` (one row per room), a room's log (`adviser replay` replays
//! it), the room columns of `sessions.csv` (per participant: room, seat,
//! partner, rounds the bot played, defaulted rounds, disconnects), and
//! `steps.csv` with one row per round and seat.

use std::collections::HashMap;
use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use kitchen::crowd::{Controller, CrowdLog, CrowdRecord};

use crate::app::AppState;
use crate::auth::Researcher;
use crate::error::{AppError, ErrorCode};
use crate::export::{
    STEP_COLUMNS, advice_cells, csv_line, name_of, pose_cells, session_record, stream, study_session_columns,
};
use store::{Snapshot, StoreError};
use study::rows::{RoomRow, iso8601};

/// The columns `sessions.csv` has after today's in a study with rooms.
pub const ROOM_SESSION_COLUMNS: [&str; 7] =
    ["room", "seat", "partner_id", "simulated_partner", "bot_rounds", "defaulted_rounds", "disconnects"];

/// The columns of `rooms.csv`.
pub const ROOMS_COLUMNS: [&str; 14] = [
    "room",
    "condition",
    "humans",
    "simulated_seats",
    "bot_seats",
    "participant_ids",
    "status",
    "created",
    "started",
    "ended",
    "rounds",
    "robot_burgers",
    "defaulted_rounds",
    "pilot",
];

/// The columns `steps.csv` has after today's in a study with rooms.
pub const ROOM_STEP_COLUMNS: [&str; 5] = ["room", "seat", "controller", "defaulted", "blocked"];

/// One seat's part of `sessions.csv`.
#[derive(Clone, Debug, Default)]
pub struct SeatSummary {
    cells: Vec<String>,
}

/// Every room of a study with its parsed log (`None`: not started), in creation order.
pub fn rooms_with_logs(db: &Snapshot<'_>, study: &str) -> Result<Vec<(RoomRow, Option<CrowdLog>)>, StoreError> {
    let mut out = Vec::new();
    for row in db.rooms(study)? {
        let lines = db.room_lines(row.id)?;
        let log = if lines.is_empty() {
            None
        } else {
            Some(
                CrowdLog::from_jsonl(&lines.join("\n"))
                    .map_err(|e| StoreError::Corrupt(format!("room {}: {e}", row.room)))?,
            )
        };
        out.push((row, log));
    }
    Ok(out)
}

/// Per session key, its seat's cells of `sessions.csv`.
pub fn seat_index(rooms: &[(RoomRow, Option<CrowdLog>)]) -> HashMap<String, SeatSummary> {
    let mut out = HashMap::new();
    for (row, log) in rooms {
        let results = log.as_ref().map(CrowdLog::results).unwrap_or_default();
        for s in &row.seats {
            let Some(key) = &s.session else { continue };
            let partners: Vec<&str> =
                row.seats.iter().filter(|o| o.seat != s.seat).map(|o| o.participant_id.as_str()).collect();
            let simulated = row.seats.iter().any(|o| o.seat != s.seat && o.session.is_none());
            let r = results.get(s.seat as usize);
            let n = |f: fn(&kitchen::crowd::CrowdResult) -> u32| r.map_or(0, f).to_string();
            let cells = vec![
                row.room.clone(),
                (s.seat + 1).to_string(),
                partners.join(";"),
                if simulated { "True" } else { "False" }.to_string(),
                n(|r| r.bot_rounds),
                n(|r| r.defaulted_rounds),
                n(|r| r.disconnects),
            ];
            out.insert(key.clone(), SeatSummary { cells });
        }
    }
    out
}

/// `sessions.csv` of a study with rooms: today's columns and the seat's.
pub fn sessions_csv_rows(
    state: &AppState,
    db: &Snapshot<'_>,
    cutoff: i64,
    sink: &mut dyn FnMut(&[u8]) -> bool,
) -> Result<(), StoreError> {
    let index = seat_index(&rooms_with_logs(db, &state.study.id)?);
    let mut cols: Vec<String> = study_session_columns(&state.study);
    cols.extend(ROOM_SESSION_COLUMNS.iter().map(|s| s.to_string()));
    if !sink(&csv_line(&cols)) {
        return Ok(());
    }
    let empty = SeatSummary { cells: vec![String::new(); ROOM_SESSION_COLUMNS.len()] };
    db.for_each_session(&state.study.id, |row| {
        let mut cells = session_record(state, &row, cutoff);
        cells.extend(index.get(&row.session).unwrap_or(&empty).cells.iter().cloned());
        sink(&csv_line(&cells))
    })
}

fn room_cells(row: &RoomRow, log: Option<&CrowdLog>) -> Vec<String> {
    let steps = log.map_or(&[][..], |l| &l.steps[..]);
    let bot_seats = (0..row.humans as usize)
        .filter(|&h| steps.iter().any(|r| r.seats.get(h).is_some_and(|s| s.controller == Controller::Bot)))
        .count();
    let defaulted: usize = steps.iter().map(|r| r.seats.iter().filter(|s| s.defaulted).count()).sum();
    vec![
        row.room.clone(),
        row.condition.name().to_string(),
        row.humans.to_string(),
        row.simulated().to_string(),
        bot_seats.to_string(),
        row.seats.iter().map(|s| s.participant_id.as_str()).collect::<Vec<_>>().join(";"),
        row.status().to_string(),
        iso8601(row.created_ms),
        row.started_ms.map(iso8601).unwrap_or_default(),
        row.ended_ms.map(iso8601).unwrap_or_default(),
        steps.len().to_string(),
        steps.last().map_or(0, |r| r.robot_burgers).to_string(),
        defaulted.to_string(),
        if row.pilot { "True" } else { "False" }.to_string(),
    ]
}

/// `GET /api/export/sessions.csv`: today's export, or with a room study the seats' columns too.
pub async fn sessions_csv(r: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    if state.rooms.is_none() {
        return crate::export::sessions_csv(r, State(state)).await;
    }
    let st = Arc::clone(&state);
    let cutoff = state.study.abandoned_before(study::ids::now_ms());
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "sessions.csv", move |db, sink| {
        sessions_csv_rows(&st, db, cutoff, sink)
    }))
}

/// `GET /api/export/steps.csv`: one row per step, or with a room study per round and seat.
pub async fn steps_csv(r: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    if state.rooms.is_none() {
        return crate::export::steps_csv(r, State(state)).await;
    }
    let st = Arc::clone(&state);
    let kitchens = crate::export::version_kitchens(&state).await?;
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "steps.csv", move |db, sink| {
        steps_csv_rows(&st, &kitchens, db, sink)
    }))
}

/// `GET /api/export/rooms.csv`.
pub async fn rooms_csv(_: Researcher, State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let st = Arc::clone(&state);
    Ok(stream(state.store.clone(), "text/csv; charset=utf-8", "rooms.csv", move |db, sink| {
        let cols: Vec<String> = ROOMS_COLUMNS.iter().map(|s| s.to_string()).collect();
        if !sink(&csv_line(&cols)) {
            return Ok(());
        }
        for (row, log) in rooms_with_logs(db, &st.study.id)? {
            if !sink(&csv_line(&room_cells(&row, log.as_ref()))) {
                break;
            }
        }
        Ok(())
    }))
}

/// `GET /api/export/rooms/{room}/log`: the room's log as stored (JSON lines).
pub async fn room_log(
    _: Researcher,
    State(state): State<Arc<AppState>>,
    Path(room): Path<String>,
) -> Result<Response, AppError> {
    let unknown = || AppError::new(ErrorCode::NotFound, "no such room");
    if room.len() != 32 || !room.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(unknown());
    }
    let row = state.store.room(&room).await?.filter(|r| r.study == state.study.id).ok_or_else(unknown)?;
    let mut text = state.store.room_lines(row.id).await?.join("\n");
    if !text.is_empty() {
        text.push('\n');
    }
    Ok((
        [
            (header::CONTENT_TYPE, "application/x-ndjson".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"room-{room}.jsonl\"")),
        ],
        text,
    )
        .into_response())
}

/// One `steps.csv` row of seat `h` in a round.
fn seat_step_cells(layout: &layout::Layout, row: &RoomRow, h: usize, r: &CrowdRecord) -> Vec<String> {
    let b = |v: bool| if v { "True" } else { "False" }.to_string();
    let seat = &row.seats[h];
    let [hx, hy, hr] = r.humans.get(h).map_or_else(Default::default, |p| pose_cells(layout, p));
    let [rx, ry, rr] = pose_cells(layout, &r.robot_pose);
    let [advice, forbidden, encouraged, text] =
        r.advice.get(h).map_or_else(|| advice_cells(&kitchen::Advice::None), advice_cells);
    let info = r.seats.get(h);
    let mut cells = vec![
        seat.participant_id.clone(),
        seat.session.clone().unwrap_or_default(),
        row.condition.name().to_string(),
        r.index.to_string(),
        r.time_ms.map(|t| t.to_string()).unwrap_or_default(),
        r.inputs.get(h).map(name_of).unwrap_or_default(),
        r.human_moves.get(h).map(name_of).unwrap_or_default(),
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
        r.followed.get(h).copied().flatten().map(b).unwrap_or_default(),
        b(r.collisions.get(h).copied().unwrap_or(false)),
        b(r.violations.get(h).copied().unwrap_or(false)),
        b(r.reset),
        r.human_inventories.get(h).map(|i| i.join(";")).unwrap_or_default(),
        r.robot_inventory.join(";"),
        r.human_burgers.get(h).copied().unwrap_or(0).to_string(),
        r.robot_burgers.to_string(),
        r.state_hash.clone(),
        b(row.pilot),
    ];
    cells.extend([
        row.room.clone(),
        (h + 1).to_string(),
        info.map_or("human", |i| if i.controller == Controller::Bot { "bot" } else { "human" }).to_string(),
        b(info.is_some_and(|i| i.defaulted)),
        r.blocked.get(h).copied().flatten().map(|d| name_of(&d)).unwrap_or_default(),
    ]);
    cells
}

/// `steps.csv` of a study with rooms: one row per round and seat, each
/// room's trays named by its scenario version (`kitchens`, by tables hash).
pub fn steps_csv_rows(
    state: &AppState,
    kitchens: &crate::export::Kitchens,
    db: &Snapshot<'_>,
    sink: &mut dyn FnMut(&[u8]) -> bool,
) -> Result<(), StoreError> {
    let mut cols: Vec<String> = STEP_COLUMNS.iter().map(|s| s.to_string()).collect();
    cols.extend(ROOM_STEP_COLUMNS.iter().map(|s| s.to_string()));
    if !sink(&csv_line(&cols)) {
        return Ok(());
    }
    let from_file = state.versions.from_file();
    for row in db.rooms(&state.study.id)? {
        let layout = row.tables_hash.as_ref().and_then(|h| kitchens.get(h)).unwrap_or(from_file.kitchen()).layout();
        let lines = db.room_lines(row.id)?;
        for line in lines.iter().skip(1) {
            let Ok(r) = serde_json::from_str::<CrowdRecord>(line) else { continue };
            for h in 0..row.seats.len() {
                if !sink(&csv_line(&seat_step_cells(layout, &row, h, &r))) {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}
