//! Copying a study store to another (`adviser migrate`) and to a portable
//! SQLite file (the `study.sqlite` export of a PostgreSQL store), checked by
//! counts and a hash of every session's and every room's log on both sides.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::error::StoreError;
use super::handle::{Snapshot, Store};
use super::sqlite;
use study::rows::{DeclineRow, RoomRow, ScenarioVersion, SessionRow};

/// What a copy did, per study.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CopyReport {
    /// Per study id: sessions and lines in the source, sessions copied,
    /// sessions the destination held already (identical, or the copy fails).
    pub studies: BTreeMap<String, StudyCopy>,
    /// Metadata keys copied (`secret.` keys included: they are the server's own).
    pub meta_copied: Vec<String>,
    /// Metadata keys the destination held already with another value (kept).
    pub meta_kept: Vec<String>,
    /// Scenario versions (study, number in the source) the destination did not hold.
    pub versions_copied: Vec<(String, u32)>,
}

/// One study's copy.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct StudyCopy {
    /// Sessions in the source.
    pub sessions: u64,
    /// Log lines in the source.
    pub lines: u64,
    /// Sessions copied.
    pub copied: u64,
    /// Sessions the destination had already.
    pub present: u64,
    /// SHA-256 over every session's key, row and log, in key order (equal on both sides).
    pub hash: String,
    /// Declined consents in the source.
    pub declines: u64,
    /// Declined consents copied (the others the destination had already).
    pub declines_copied: u64,
    /// Rooms in the source (studies with several humans per game).
    pub rooms: u64,
    /// Rooms copied (the others the destination had already, identical).
    pub rooms_copied: u64,
    /// SHA-256 over every room's key, row, seats and log, in key order (equal on both sides).
    pub rooms_hash: String,
}

/// What one side holds of a study: per session key, its row's content and
/// its log, hashed.
#[derive(Default)]
struct Digests {
    sessions: BTreeMap<String, [u8; 32]>,
    lines: u64,
    rooms: BTreeMap<String, [u8; 32]>,
}

/// A room's digest: every stored column but the row id, its seats, then each line.
fn room_digest(row: &RoomRow, lines: &[String]) -> [u8; 32] {
    log_digest(&RoomRow { id: 0, ..row.clone() }, lines)
}

/// Every room of `study` with its log, in creation order.
fn each_room(snap: &Snapshot<'_>, study: &str) -> Result<Vec<(RoomRow, Vec<String>)>, StoreError> {
    snap.rooms(study)?
        .into_iter()
        .map(|r| {
            let lines = snap.room_lines(r.id)?;
            Ok((r, lines))
        })
        .collect()
}

/// A session's digest: every stored column but the row id, then each line.
fn digest(row: &SessionRow, lines: &[String]) -> [u8; 32] {
    log_digest(&SessionRow { id: 0, ..row.clone() }, lines)
}

/// SHA-256 of a row's every field (its `Debug` form) and then each line, length first.
fn log_digest(row: &impl std::fmt::Debug, lines: &[String]) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(format!("{row:?}").as_bytes());
    for l in lines {
        h.update((l.len() as u64).to_le_bytes());
        h.update(l.as_bytes());
    }
    h.finalize().into()
}

/// Call `each` with every session of `study` and its log, in creation
/// order, until it answers `false`; the first error ends it.
fn each_log(
    snap: &Snapshot<'_>,
    study: &str,
    mut each: impl FnMut(SessionRow, Vec<String>) -> Result<bool, StoreError>,
) -> Result<(), StoreError> {
    let mut err = None;
    snap.for_each_session(study, |row| match snap.log_lines(row.id).and_then(|lines| each(row, lines)) {
        Ok(go_on) => go_on,
        Err(e) => {
            err = Some(e);
            false
        }
    })?;
    err.map_or(Ok(()), Err)
}

fn study_digests(snap: &Snapshot<'_>) -> Result<BTreeMap<String, Digests>, StoreError> {
    let mut out = BTreeMap::new();
    for study in snap.studies()? {
        let mut d = Digests::default();
        each_log(snap, &study, |row, lines| {
            d.lines += lines.len() as u64;
            d.sessions.insert(row.session.clone(), digest(&row, &lines));
            Ok(true)
        })?;
        for (row, lines) in each_room(snap, &study)? {
            d.rooms.insert(row.room.clone(), room_digest(&row, &lines));
        }
        out.insert(study, d);
    }
    Ok(out)
}

fn combined(digests: &BTreeMap<String, [u8; 32]>) -> String {
    let mut h = Sha256::new();
    for (k, v) in digests {
        h.update(k.as_bytes());
        h.update(v);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Copy every study, session, log line, room (its seats and log) and
/// metadata value of `from` into `to`, then read both back and compare
/// counts and per-session and per-room hashes. A session or room already in
/// `to` is not copied again (so a copy that stopped can be run again), but
/// must be identical. Any difference is an error naming the session or room.
pub async fn copy_store(from: &Store, to: &Store) -> Result<CopyReport, StoreError> {
    let mut report = CopyReport::default();
    // The source is read in one snapshot on a blocking thread; sessions
    // cross to the async side through a small channel.
    let (tx, mut rx) = tokio::sync::mpsc::channel::<Item>(64);
    let reader = from.snapshot(move |snap| {
        let meta = snap.meta()?;
        let mut declines = Vec::new();
        let studies = snap.studies()?;
        for study in &studies {
            each_log(snap, study, |row, lines| Ok(tx.blocking_send(Item::Session(Box::new(row), lines)).is_ok()))?;
            declines.extend(snap.declines(study)?);
        }
        // Rooms after every session: their seats name sessions.
        for study in &studies {
            for (row, lines) in each_room(snap, study)? {
                if tx.blocking_send(Item::Room(row, lines)).is_err() {
                    break;
                }
            }
        }
        Ok((meta, declines, snap.scenario_versions()?))
    });
    let writer = async {
        let mut copied: BTreeMap<String, (u64, u64)> = BTreeMap::new();
        let mut rooms_copied: BTreeMap<String, u64> = BTreeMap::new();
        while let Some(item) = rx.recv().await {
            match item {
                Item::Session(row, lines) => {
                    let study = row.study.clone();
                    let ok = to.import(*row, lines).await?;
                    let e = copied.entry(study).or_default();
                    if ok { e.0 += 1 } else { e.1 += 1 }
                }
                Item::Room(row, lines) => {
                    let study = row.study.clone();
                    if to.import_room(row, lines).await? {
                        *rooms_copied.entry(study).or_default() += 1;
                    }
                }
            }
        }
        Ok::<_, StoreError>((copied, rooms_copied))
    };
    let (read, copied) = tokio::join!(reader, writer);
    let ((meta, declines, versions), (copied, rooms_copied)) = (read?, copied?);
    let mut declines_copied: BTreeMap<String, u64> = BTreeMap::new();
    let mut declines_seen: BTreeMap<String, u64> = BTreeMap::new();
    let mut present: BTreeMap<String, Vec<DeclineRow>> = BTreeMap::new();
    for d in declines {
        if !present.contains_key(&d.study) {
            present.insert(d.study.clone(), to.declines(&d.study).await?);
        }
        *declines_seen.entry(d.study.clone()).or_default() += 1;
        let same = |o: &DeclineRow| DeclineRow { id: 0, ..o.clone() } == DeclineRow { id: 0, ..d.clone() };
        if !present[&d.study].iter().any(same) {
            *declines_copied.entry(d.study.clone()).or_default() += 1;
            to.decline(DeclineRow { id: 0, ..d }).await?;
        }
    }
    for (k, v) in meta {
        if to.set_meta(&k, &v, false).await? {
            report.meta_copied.push(k);
        } else if to.meta(&k).await?.as_deref() != Some(v.as_str()) {
            report.meta_kept.push(k);
        }
    }
    copy_versions(to, versions, &mut report).await?;
    // Read both sides back and compare.
    let src = from.snapshot(study_digests).await?;
    let dst = to.snapshot(study_digests).await?;
    for (study, d) in &src {
        let Some(o) = dst.get(study) else {
            return Err(StoreError::Corrupt(format!("study `{study}` is missing from the copy")));
        };
        same_in_copy(study, "session", &d.sessions, &o.sessions, "row or log")?;
        same_in_copy(study, "room", &d.rooms, &o.rooms, "row, seats or log")?;
        let (c, p) = copied.get(study).copied().unwrap_or_default();
        let declines = declines_seen.get(study).copied().unwrap_or(0);
        let held = to.declines(study).await?.len() as u64;
        if held < declines {
            return Err(StoreError::Corrupt(format!(
                "study `{study}`: {declines} declined consents in the source, {held} in the copy"
            )));
        }
        report.studies.insert(
            study.clone(),
            StudyCopy {
                sessions: d.sessions.len() as u64,
                lines: d.lines,
                copied: c,
                present: p,
                hash: combined(&d.sessions),
                declines,
                declines_copied: declines_copied.get(study).copied().unwrap_or(0),
                rooms: d.rooms.len() as u64,
                rooms_copied: rooms_copied.get(study).copied().unwrap_or(0),
                rooms_hash: combined(&d.rooms),
            },
        );
    }
    Ok(report)
}

/// Record every scenario version in `to` (a known hash keeps its number
/// there; the newest `current_ms` of both sides stays), then check that
/// `to` holds each with the same text.
async fn copy_versions(to: &Store, versions: Vec<ScenarioVersion>, report: &mut CopyReport) -> Result<(), StoreError> {
    let mut held: BTreeMap<String, Vec<ScenarioVersion>> = BTreeMap::new();
    for v in versions {
        if !held.contains_key(&v.study) {
            held.insert(v.study.clone(), to.scenario_versions(&v.study).await?);
        }
        if !held[&v.study].iter().any(|h| h.tables_hash == v.tables_hash) {
            report.versions_copied.push((v.study.clone(), v.number));
        }
        let stored = to.record_version(v.clone(), true).await?;
        if stored.scenario_toml != v.scenario_toml || stored.scenario != v.scenario {
            return Err(StoreError::Corrupt(format!(
                "scenario version {} of `{}` (tables {}) has another text in the destination",
                v.number, v.study, v.tables_hash
            )));
        }
    }
    Ok(())
}

/// Every one of `src`'s digests (of a `what`, by key) is in `dst`, equal.
fn same_in_copy(
    study: &str,
    what: &str,
    src: &BTreeMap<String, [u8; 32]>,
    dst: &BTreeMap<String, [u8; 32]>,
    parts: &str,
) -> Result<(), StoreError> {
    for (key, h) in src {
        match dst.get(key) {
            None => return Err(StoreError::Corrupt(format!("{what} {key} of `{study}` is missing from the copy"))),
            Some(g) if g != h => {
                return Err(StoreError::Corrupt(format!(
                    "{what} {key} of `{study}` differs between the source and the copy ({parts})"
                )));
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// What crosses from the source's snapshot to the destination's writer.
enum Item {
    Session(Box<SessionRow>, Vec<String>),
    Room(RoomRow, Vec<String>),
}

/// Write everything `snap` holds into a new SQLite file at `dest` (one
/// transaction), leaving out `secret.` metadata.
pub(super) fn snapshot_to_sqlite(snap: &Snapshot<'_>, dest: &Path) -> Result<(), StoreError> {
    let mut conn = sqlite::new_copy(dest)?;
    let tx = conn.transaction()?;
    for (k, v) in snap.meta()? {
        if !k.starts_with("secret.") {
            tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", [&k, &v])?;
        }
    }
    for study in snap.studies()? {
        each_log(snap, &study, |row, lines| sqlite::import(&tx, &row, &lines).map(|_| true))?;
        for d in snap.declines(&study)? {
            sqlite::import_decline(&tx, &d)?;
        }
    }
    for study in snap.studies()? {
        for (row, lines) in each_room(snap, &study)? {
            sqlite::import_room(&tx, &row, &lines)?;
        }
    }
    for v in snap.scenario_versions()? {
        sqlite::import_version(&tx, &v)?;
    }
    tx.commit()?;
    Ok(())
}

impl Store {
    /// A consistent, portable SQLite copy of the whole database at `dest`
    /// (owner-only): SQLite's online backup, or for PostgreSQL every row
    /// copied into a new SQLite file of the same schema version. Secrets
    /// (`meta` keys starting with `secret.`) are left out.
    pub async fn sqlite_copy(&self, dest: PathBuf) -> Result<(), StoreError> {
        if dest.exists() {
            return Err(StoreError::Io(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!("{} exists already", dest.display()),
            )));
        }
        match self {
            Store::Sqlite(s) => s.backup(dest).await,
            Store::Postgres(_) => {
                let dest2 = dest.clone();
                self.snapshot(move |snap| snapshot_to_sqlite(snap, &dest2)).await
            }
        }
    }
}
