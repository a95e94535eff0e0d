//! The SQLite backend's rooms: creating a room (its condition balanced over
//! the study's rooms, its seats tied to sessions), appending rounds to its
//! log with each seat's results, and reading rooms back.

use rusqlite::{Connection, OptionalExtension, params};

use super::decode::room_head;
use crate::columns::ROOM_COLUMNS;
use crate::error::StoreError;
use study::rows::{Appended, NewRoom, RoomAppend, RoomCreated, RoomRow, SeatRow};

fn with_seats(c: &Connection, mut room: RoomRow) -> rusqlite::Result<RoomRow> {
    room.seats = c
        .prepare_cached("SELECT seat, session, participant_id FROM room_seats WHERE rid = ?1 ORDER BY seat")?
        .query_map([room.id], |r| Ok(SeatRow { seat: r.get(0)?, session: r.get(1)?, participant_id: r.get(2)? }))?
        .collect::<Result<_, _>>()?;
    Ok(room)
}

/// One room by key.
pub(super) fn room(c: &Connection, key: &str) -> rusqlite::Result<Option<RoomRow>> {
    let head = c
        .prepare_cached(&format!("SELECT {ROOM_COLUMNS} FROM rooms WHERE room = ?1"))?
        .query_row([key], room_head)
        .optional()?;
    head.map(|h| with_seats(c, h)).transpose()
}

/// The room a session has a seat in.
pub(super) fn room_of(c: &Connection, session: &str) -> rusqlite::Result<Option<RoomRow>> {
    let head = c
        .prepare_cached(&format!(
            "SELECT {ROOM_COLUMNS} FROM rooms WHERE id = (SELECT rid FROM room_seats WHERE session = ?1)"
        ))?
        .query_row([session], room_head)
        .optional()?;
    head.map(|h| with_seats(c, h)).transpose()
}

/// Every room of a study in creation order; only the unfinished ones with `open`.
pub(super) fn rooms(c: &Connection, study: &str, open: bool) -> rusqlite::Result<Vec<RoomRow>> {
    let filter = if open { " AND ended_ms IS NULL AND failed IS NULL" } else { "" };
    let heads = c
        .prepare_cached(&format!("SELECT {ROOM_COLUMNS} FROM rooms WHERE study = ?1{filter} ORDER BY id"))?
        .query_map([study], room_head)?
        .collect::<Result<Vec<_>, _>>()?;
    heads.into_iter().map(|h| with_seats(c, h)).collect()
}

/// Every line of a room's log, in order.
pub(super) fn room_lines(c: &Connection, rid: i64) -> rusqlite::Result<Vec<String>> {
    c.prepare_cached("SELECT text FROM room_lines WHERE rid = ?1 ORDER BY n")?.query_map([rid], |r| r.get(0))?.collect()
}

/// Create a room: its condition from the study's non-pilot rooms, its seats.
pub(super) fn create_room(c: &Connection, n: &NewRoom) -> Result<RoomCreated, StoreError> {
    for s in n.seats.iter().filter_map(|s| s.session.as_deref()) {
        let known: bool = c
            .prepare_cached("SELECT EXISTS (SELECT 1 FROM sessions WHERE session = ?1)")?
            .query_row([s], |r| r.get(0))?;
        let seated: bool = c
            .prepare_cached("SELECT EXISTS (SELECT 1 FROM room_seats WHERE session = ?1)")?
            .query_row([s], |r| r.get(0))?;
        if !known || seated {
            return Ok(RoomCreated::Refused(s.to_string()));
        }
    }
    let counts = c
        .prepare_cached("SELECT condition, COUNT(*) FROM rooms WHERE study = ?1 AND pilot = 0 GROUP BY condition")?
        .query_map([&n.study], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<Result<Vec<(String, u32)>, _>>()?;
    let cond = n.assign(&counts);
    c.prepare_cached(
        "INSERT INTO rooms (room, study, condition, seed, humans, pilot, created_ms, tables_hash) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    )?
    .execute(params![
        n.room,
        n.study,
        cond.name(),
        n.seed as i64,
        n.seats.len() as u32,
        n.pilot,
        n.now_ms,
        n.tables_hash
    ])?;
    let rid = c.last_insert_rowid();
    let mut ins =
        c.prepare_cached("INSERT INTO room_seats (rid, seat, session, participant_id) VALUES (?1, ?2, ?3, ?4)")?;
    let mut cond_of = c.prepare_cached("UPDATE sessions SET condition = ?2, last_seen_ms = ?3 WHERE session = ?1")?;
    for s in &n.seats {
        ins.execute(params![rid, s.seat, s.session, s.participant_id])?;
        if let Some(key) = &s.session {
            cond_of.execute(params![key, cond.name(), n.now_ms])?;
        }
    }
    Ok(RoomCreated::New(room(c, &n.room)?.expect("just inserted")))
}

/// Append rounds (only if the room holds exactly `a.from` lines), and each
/// participant seat's results.
pub(super) fn append_room(c: &Connection, a: &RoomAppend) -> Result<Appended, StoreError> {
    let changed = c
        .prepare_cached(
            "UPDATE rooms SET stored = ?2, started_ms = COALESCE(started_ms, CASE WHEN ?3 = 0 THEN ?4 END), \
             ended_ms = CASE WHEN ?5 THEN COALESCE(ended_ms, ?4) ELSE ended_ms END \
             WHERE id = ?1 AND stored = ?3 AND (?6 IS NULL OR runner = ?6)",
        )?
        .execute(params![a.rid, a.from + a.lines.len() as u32, a.from, a.now_ms, a.ended, a.runner])?;
    if changed == 0 {
        let stored: Option<u32> =
            c.prepare_cached("SELECT stored FROM rooms WHERE id = ?1")?.query_row([a.rid], |r| r.get(0)).optional()?;
        return Ok(stored.map_or(Appended::Gone, |stored| Appended::Moved { stored }));
    }
    let mut ins = c.prepare_cached("INSERT INTO room_lines (rid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in a.lines.iter().enumerate() {
        ins.execute(params![a.rid, a.from + i as u32, l])?;
    }
    let mut seat = c.prepare_cached(
        "UPDATE sessions SET steps = ?2, violations = ?3, collisions = ?4, human_burgers = ?5, robot_burgers = ?6, \
         advice_shown = ?7, advice_followed = ?8, duration_ms = ?9, last_seen_ms = ?10, \
         started_ms = COALESCE(started_ms, ?10), ended = ?11, \
         ended_ms = CASE WHEN ?11 THEN COALESCE(ended_ms, ?10) ELSE ended_ms END WHERE session = ?1",
    )?;
    for (key, p) in &a.seats {
        seat.execute(params![
            key,
            p.steps,
            p.violations,
            p.collisions,
            p.human_burgers,
            p.robot_burgers,
            p.advice_shown,
            p.advice_followed,
            p.duration_ms,
            a.now_ms,
            a.ended
        ])?;
    }
    Ok(Appended::Stored)
}

/// Insert a stored room as it is (a copy from another store): its row but
/// the row id (and no runner), its seats and its log. `false` if the room
/// key is there already.
pub(crate) fn import_room(c: &Connection, row: &RoomRow, lines: &[String]) -> Result<bool, StoreError> {
    let there: bool = c
        .prepare_cached("SELECT EXISTS (SELECT 1 FROM rooms WHERE room = ?1)")?
        .query_row([&row.room], |r| r.get(0))?;
    if there {
        return Ok(false);
    }
    c.prepare_cached(
        "INSERT INTO rooms (room, study, condition, seed, humans, pilot, created_ms, started_ms, ended_ms, stored, \
         failed, tables_hash) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
    )?
    .execute(params![
        row.room,
        row.study,
        row.condition.name(),
        row.seed as i64,
        row.humans,
        row.pilot,
        row.created_ms,
        row.started_ms,
        row.ended_ms,
        row.stored,
        row.failed,
        row.tables_hash
    ])?;
    let rid = c.last_insert_rowid();
    let mut seat =
        c.prepare_cached("INSERT INTO room_seats (rid, seat, session, participant_id) VALUES (?1, ?2, ?3, ?4)")?;
    for s in &row.seats {
        seat.execute(params![rid, s.seat, s.session, s.participant_id])?;
    }
    let mut ins = c.prepare_cached("INSERT INTO room_lines (rid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in lines.iter().enumerate() {
        ins.execute(params![rid, i as u32, l])?;
    }
    Ok(true)
}
