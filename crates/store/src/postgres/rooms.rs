//! The PostgreSQL backend's rooms: the same records and rules as SQLite's
//! (`sqlite_rooms`). A room's condition is chosen under a per-study
//! advisory lock held to the end of its transaction, so rooms that
//! instances create at once are balanced on every instance's rooms; an
//! append moves the room row on only where it holds the batch's first line
//! and, on a shared database, only while the room's lease names its runner.

use tokio_postgres::GenericClient;

use super::decode::{room_head, u32_of};
use crate::columns::ROOM_COLUMNS;
use crate::error::StoreError;
use study::rows::{Appended, NewRoom, RoomAppend, RoomCreated, RoomRow, SeatRow};

async fn with_seats(c: &impl GenericClient, mut room: RoomRow) -> Result<RoomRow, StoreError> {
    room.seats = c
        .query("SELECT seat, session, participant_id FROM room_seats WHERE rid = $1 ORDER BY seat", &[&room.id])
        .await?
        .iter()
        .map(|r| Ok(SeatRow { seat: u32_of(r.try_get(0)?), session: r.try_get(1)?, participant_id: r.try_get(2)? }))
        .collect::<Result<_, StoreError>>()?;
    Ok(room)
}

/// One room by key.
pub(super) async fn room(c: &impl GenericClient, key: &str) -> Result<Option<RoomRow>, StoreError> {
    let sql = format!("SELECT {ROOM_COLUMNS} FROM rooms WHERE room = $1");
    match c.query_opt(&sql, &[&key]).await? {
        Some(r) => Ok(Some(with_seats(c, room_head(&r)?).await?)),
        None => Ok(None),
    }
}

/// The room a session has a seat in.
pub(super) async fn room_of(c: &impl GenericClient, session: &str) -> Result<Option<RoomRow>, StoreError> {
    let sql = format!("SELECT {ROOM_COLUMNS} FROM rooms WHERE id = (SELECT rid FROM room_seats WHERE session = $1)");
    match c.query_opt(&sql, &[&session]).await? {
        Some(r) => Ok(Some(with_seats(c, room_head(&r)?).await?)),
        None => Ok(None),
    }
}

/// Every room of a study in creation order; only the unfinished ones with `open`.
pub(super) async fn rooms(c: &impl GenericClient, study: &str, open: bool) -> Result<Vec<RoomRow>, StoreError> {
    let filter = if open { " AND ended_ms IS NULL AND failed IS NULL" } else { "" };
    let sql = format!("SELECT {ROOM_COLUMNS} FROM rooms WHERE study = $1{filter} ORDER BY id");
    let mut out = Vec::new();
    for r in c.query(&sql, &[&study]).await? {
        out.push(with_seats(c, room_head(&r)?).await?);
    }
    Ok(out)
}

/// Every line of a room's log, in order.
pub(super) async fn room_lines(c: &impl GenericClient, rid: i64) -> Result<Vec<String>, StoreError> {
    Ok(c.query("SELECT text FROM room_lines WHERE rid = $1 ORDER BY n", &[&rid])
        .await?
        .iter()
        .map(|r| r.try_get(0))
        .collect::<Result<_, _>>()?)
}

/// Create a room under its study's room lock.
pub(super) async fn create_room(c: &impl GenericClient, n: &NewRoom, lock: i64) -> Result<RoomCreated, StoreError> {
    c.execute("SELECT pg_advisory_xact_lock($1)", &[&lock]).await?;
    for s in n.seats.iter().filter_map(|s| s.session.as_deref()) {
        let r = c
            .query_one(
                "SELECT EXISTS (SELECT 1 FROM sessions WHERE session = $1), \
                 EXISTS (SELECT 1 FROM room_seats WHERE session = $1)",
                &[&s],
            )
            .await?;
        let (known, seated): (bool, bool) = (r.try_get(0)?, r.try_get(1)?);
        if !known || seated {
            return Ok(RoomCreated::Refused(s.to_string()));
        }
    }
    let counts = c
        .query(
            "SELECT condition, COUNT(*)::INTEGER FROM rooms WHERE study = $1 AND NOT pilot GROUP BY condition",
            &[&n.study],
        )
        .await?
        .iter()
        .map(|r| Ok((r.try_get(0)?, u32_of(r.try_get(1)?))))
        .collect::<Result<Vec<(String, u32)>, StoreError>>()?;
    let cond = n.assign(&counts);
    let humans = n.seats.len() as i32;
    let rid: i64 = c
        .query_one(
            "INSERT INTO rooms (room, study, condition, seed, humans, pilot, created_ms, tables_hash) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8) RETURNING id",
            &[&n.room, &n.study, &cond.name(), &(n.seed as i64), &humans, &n.pilot, &n.now_ms, &n.tables_hash],
        )
        .await?
        .try_get(0)?;
    for s in &n.seats {
        let seat = s.seat as i32;
        c.execute(
            "INSERT INTO room_seats (rid, seat, session, participant_id) VALUES ($1, $2, $3, $4)",
            &[&rid, &seat, &s.session, &s.participant_id],
        )
        .await?;
        if let Some(key) = &s.session {
            c.execute(
                "UPDATE sessions SET condition = $2, last_seen_ms = $3 WHERE session = $1",
                &[key, &cond.name(), &n.now_ms],
            )
            .await?;
        }
    }
    Ok(RoomCreated::New(room(c, &n.room).await?.ok_or_else(|| StoreError::Corrupt("a room just inserted".into()))?))
}

/// Append rounds (only if the room holds exactly `a.from` lines), and each
/// participant seat's results.
pub(super) async fn append_room(c: &impl GenericClient, a: &RoomAppend) -> Result<Appended, StoreError> {
    let (to, from) = ((a.from as usize + a.lines.len()) as i32, a.from as i32);
    let changed = c
        .execute(
            "UPDATE rooms SET stored = $2, started_ms = COALESCE(started_ms, CASE WHEN $3 = 0 THEN $4::BIGINT END), \
             ended_ms = CASE WHEN $5 THEN COALESCE(ended_ms, $4) ELSE ended_ms END \
             WHERE id = $1 AND stored = $3 AND ($6::TEXT IS NULL OR runner = $6)",
            &[&a.rid, &to, &from, &a.now_ms, &a.ended, &a.runner],
        )
        .await?;
    if changed == 0 {
        // Moved on by another writer, or another instance took the lease:
        // either way this writer's lines are not the room's.
        let stored = c.query_opt("SELECT stored FROM rooms WHERE id = $1", &[&a.rid]).await?;
        return Ok(match stored {
            Some(r) => Appended::Moved { stored: u32_of(r.try_get(0)?) },
            None => Appended::Gone,
        });
    }
    let ns: Vec<i32> = (0..a.lines.len() as i32).map(|i| from + i).collect();
    c.execute(
        "INSERT INTO room_lines (rid, n, text) SELECT $1, * FROM unnest($2::INTEGER[], $3::TEXT[])",
        &[&a.rid, &ns, &a.lines],
    )
    .await?;
    for (key, p) in &a.seats {
        let ints: Vec<i32> = [p.steps, p.violations, p.collisions, p.human_burgers, p.robot_burgers, p.advice_shown]
            .iter()
            .chain(std::iter::once(&p.advice_followed))
            .map(|&v| v.min(i32::MAX as u32) as i32)
            .collect();
        c.execute(
            "UPDATE sessions SET steps = $2, violations = $3, collisions = $4, human_burgers = $5, \
             robot_burgers = $6, advice_shown = $7, advice_followed = $8, duration_ms = $9, last_seen_ms = $10, \
             started_ms = COALESCE(started_ms, $10), ended = $11, \
             ended_ms = CASE WHEN $11 THEN COALESCE(ended_ms, $10) ELSE ended_ms END WHERE session = $1",
            &[
                key,
                &ints[0],
                &ints[1],
                &ints[2],
                &ints[3],
                &ints[4],
                &ints[5],
                &ints[6],
                &p.duration_ms,
                &a.now_ms,
                &a.ended,
            ],
        )
        .await?;
    }
    Ok(Appended::Stored)
}

/// Insert a stored room as it is (a copy from another store): its row but
/// the row id (and no runner), its seats and its log. `false` if the room
/// key is there already.
pub(super) async fn import_room(c: &impl GenericClient, row: &RoomRow, lines: &[String]) -> Result<bool, StoreError> {
    if c.query_opt("SELECT 1 FROM rooms WHERE room = $1", &[&row.room]).await?.is_some() {
        return Ok(false);
    }
    let (humans, stored) = (row.humans as i32, row.stored as i32);
    let rid: i64 = c
        .query_one(
            "INSERT INTO rooms (room, study, condition, seed, humans, pilot, created_ms, started_ms, ended_ms, stored, \
             failed, tables_hash) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) RETURNING id",
            &[
                &row.room,
                &row.study,
                &row.condition.name(),
                &(row.seed as i64),
                &humans,
                &row.pilot,
                &row.created_ms,
                &row.started_ms,
                &row.ended_ms,
                &stored,
                &row.failed,
                &row.tables_hash,
            ],
        )
        .await?
        .try_get(0)?;
    for s in &row.seats {
        c.execute(
            "INSERT INTO room_seats (rid, seat, session, participant_id) VALUES ($1, $2, $3, $4)",
            &[&rid, &(s.seat as i32), &s.session, &s.participant_id],
        )
        .await?;
    }
    let ns: Vec<i32> = (0..lines.len() as i32).collect();
    c.execute(
        "INSERT INTO room_lines (rid, n, text) SELECT $1, * FROM unnest($2::INTEGER[], $3::TEXT[])",
        &[&rid, &ns, &lines],
    )
    .await?;
    Ok(true)
}
