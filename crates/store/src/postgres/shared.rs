//! Rooms across several instances on one PostgreSQL database: the study's
//! one lobby (rows every instance keeps fresh; matching under a per-study
//! advisory lock that one instance at a time holds), rooms' leases (taken
//! with a compare-and-set, expired ones with `FOR UPDATE SKIP LOCKED`), and
//! the channel between instances (`LISTEN`/`NOTIFY`, [`Notifier`],
//! [`Listener`]).
//!
//! **Invariant:** a room has at most one runner whose lease has not run
//! out, and an append holds only while the room's lease names the writer
//! (`rooms::append_room`), so a runner that lost its lease stores nothing.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use futures_util::StreamExt;
use tokio::sync::mpsc;
use tokio_postgres::{AsyncMessage, GenericClient, NoTls};

use super::PgStore;
use super::decode::condition;
use super::schema::study_lock;
use crate::error::StoreError;
use study::rows::{Claim, LobbyEntry, NewRoom, RoomCreated, RoomRow};

/// A notification's payload is under 8000 bytes; longer messages go in frames of at most this many.
const FRAME: usize = 7000;

impl PgStore {
    /// Keep `mine` (this instance's waiting participants) in the study's
    /// lobby as seen now (a participant's first arrival is kept, whichever
    /// instance it waited on before), then read every entry seen since
    /// `live_after_ms`, first arrival first.
    pub async fn lobby_refresh(
        &self,
        study: &str,
        instance: &str,
        mine: &[LobbyEntry],
        now_ms: i64,
        live_after_ms: i64,
    ) -> Result<Vec<LobbyEntry>, StoreError> {
        let c = self.pool.get().await?;
        if !mine.is_empty() {
            let sessions: Vec<&str> = mine.iter().map(|e| e.session.as_str()).collect();
            let pids: Vec<&str> = mine.iter().map(|e| e.participant_id.as_str()).collect();
            let pilots: Vec<bool> = mine.iter().map(|e| e.pilot).collect();
            let forced: Vec<Option<&str>> = mine.iter().map(|e| e.forced.map(|f| f.name())).collect();
            let since: Vec<i64> = mine.iter().map(|e| e.since_ms).collect();
            c.execute(
                "INSERT INTO lobby (session, study, participant_id, pilot, forced, since_ms, seen_ms, instance) \
                 SELECT s, $1, p, pl, f, si, $7, $8 FROM unnest($2::TEXT[], $3::TEXT[], $4::BOOLEAN[], $5::TEXT[], \
                 $6::BIGINT[]) AS t(s, p, pl, f, si) \
                 ON CONFLICT (session) DO UPDATE SET seen_ms = EXCLUDED.seen_ms, instance = EXCLUDED.instance, \
                 since_ms = LEAST(lobby.since_ms, EXCLUDED.since_ms)",
                &[&study, &sessions, &pids, &pilots, &forced, &since, &now_ms, &instance],
            )
            .await?;
        }
        live_entries(&**c, study, live_after_ms).await
    }

    /// A participant left this instance's lobby (its row stays if it waits on another instance now).
    pub async fn lobby_leave(&self, session: &str, instance: &str) -> Result<(), StoreError> {
        let c = self.pool.get().await?;
        c.execute("DELETE FROM lobby WHERE session = $1 AND instance = $2", &[&session, &instance]).await?;
        Ok(())
    }

    /// Match the study's lobby, if no other instance is matching it now:
    /// `form` is given every live entry (first arrival first) and says
    /// which rooms to create; each is created as [`crate::Store::create_room`]
    /// would (balanced under the study's room lock), with `instance` as its
    /// runner holding a lease until `now_ms + lease_ms`, and its
    /// participants leave the lobby; all in one transaction. The rooms
    /// created, in order.
    pub async fn lobby_match(
        &self,
        study: &str,
        instance: &str,
        live_after_ms: i64,
        now_ms: i64,
        lease_ms: i64,
        form: impl FnOnce(&[LobbyEntry]) -> Vec<NewRoom>,
    ) -> Result<Vec<RoomRow>, StoreError> {
        let mut c = self.pool.get().await?;
        let tx = c.transaction().await?;
        let got: bool = tx
            .query_one("SELECT pg_try_advisory_xact_lock($1)", &[&study_lock(&format!("lobby:{study}"))])
            .await?
            .try_get(0)?;
        if !got {
            return Ok(Vec::new());
        }
        // A participant seated meanwhile (on any instance) is not waiting any more.
        tx.execute(
            "DELETE FROM lobby l WHERE study = $1 AND EXISTS (SELECT 1 FROM room_seats s WHERE s.session = l.session)",
            &[&study],
        )
        .await?;
        let entries = live_entries(&*tx, study, live_after_ms).await?;
        let mut made = Vec::new();
        let lock = study_lock(&format!("rooms:{study}"));
        for n in form(&entries) {
            let row = match super::rooms::create_room(&*tx, &n, lock).await? {
                RoomCreated::New(row) => row,
                RoomCreated::Refused(_) => continue,
            };
            tx.execute(
                "UPDATE rooms SET runner = $2, lease_until_ms = $3 WHERE id = $1",
                &[&row.id, &instance, &(now_ms + lease_ms)],
            )
            .await?;
            let seated: Vec<&str> = n.seats.iter().filter_map(|s| s.session.as_deref()).collect();
            tx.execute("DELETE FROM lobby WHERE session = ANY($1)", &[&seated]).await?;
            made.push(row);
        }
        tx.commit().await?;
        Ok(made)
    }

    /// Which of `sessions` have a seat now: (session, room key, seat).
    pub async fn seated(&self, sessions: &[String]) -> Result<Vec<(String, String, u32)>, StoreError> {
        let c = self.pool.get().await?;
        c.query(
            "SELECT s.session, r.room, s.seat FROM room_seats s JOIN rooms r ON r.id = s.rid WHERE s.session = ANY($1)",
            &[&sessions],
        )
        .await?
        .iter()
        .map(|r| Ok((r.try_get(0)?, r.try_get(1)?, r.try_get::<_, i32>(2)?.max(0) as u32)))
        .collect()
    }

    /// Take the lease of room `key` for `instance` (until `now_ms +
    /// lease_ms`): where it has no runner, is this instance's already, or
    /// its lease has run out.
    pub async fn claim_room(&self, key: &str, instance: &str, now_ms: i64, lease_ms: i64) -> Result<Claim, StoreError> {
        let c = self.pool.get().await?;
        let taken = c
            .query_opt(
                "UPDATE rooms SET runner = $2, lease_until_ms = $4 WHERE room = $1 AND ended_ms IS NULL \
                 AND failed IS NULL AND (runner IS NULL OR runner = $2 OR lease_until_ms < $3) RETURNING id",
                &[&key, &instance, &now_ms, &(now_ms + lease_ms)],
            )
            .await?;
        if taken.is_some() {
            return match super::rooms::room(&**c, key).await? {
                Some(row) => Ok(Claim::Claimed(row)),
                None => Ok(Claim::Closed),
            };
        }
        let r = c
            .query_opt("SELECT runner, ended_ms IS NULL AND failed IS NULL FROM rooms WHERE room = $1", &[&key])
            .await?;
        Ok(match r {
            Some(r) if r.try_get::<_, bool>(1)? => match r.try_get::<_, Option<String>>(0)? {
                Some(runner) => Claim::Held { runner },
                None => Claim::Closed,
            },
            _ => Claim::Closed,
        })
    }

    /// Renew `instance`'s leases of rooms `rids`; the ids whose lease it
    /// still held (a room missing has been taken by another instance, or ended).
    pub async fn renew_leases(
        &self,
        instance: &str,
        rids: &[i64],
        now_ms: i64,
        lease_ms: i64,
    ) -> Result<Vec<i64>, StoreError> {
        let c = self.pool.get().await?;
        c.query(
            "UPDATE rooms SET lease_until_ms = $3 WHERE id = ANY($1) AND runner = $2 RETURNING id",
            &[&rids, &instance, &(now_ms + lease_ms)],
        )
        .await?
        .iter()
        .map(|r| Ok(r.try_get(0)?))
        .collect()
    }

    /// Give up `instance`'s leases of rooms `rids` at once (a stopping
    /// instance: another takes the rooms without waiting for them to run out).
    pub async fn release_leases(&self, instance: &str, rids: &[i64]) -> Result<(), StoreError> {
        let c = self.pool.get().await?;
        c.execute("UPDATE rooms SET lease_until_ms = 0 WHERE id = ANY($1) AND runner = $2", &[&rids, &instance])
            .await?;
        Ok(())
    }

    /// Take up to `limit` of the study's unfinished rooms whose lease ran
    /// out before `now_ms` (or that have no runner): rows another instance
    /// is taking at the same moment are skipped, not waited for.
    pub async fn take_expired(
        &self,
        study: &str,
        instance: &str,
        now_ms: i64,
        lease_ms: i64,
        limit: i64,
    ) -> Result<Vec<RoomRow>, StoreError> {
        let c = self.pool.get().await?;
        let keys: Vec<String> = c
            .query(
                "UPDATE rooms SET runner = $2, lease_until_ms = $4 WHERE id IN (SELECT id FROM rooms \
                 WHERE study = $1 AND ended_ms IS NULL AND failed IS NULL \
                 AND (runner IS NULL OR lease_until_ms < $3) ORDER BY id LIMIT $5 FOR UPDATE SKIP LOCKED) \
                 RETURNING room",
                &[&study, &instance, &now_ms, &(now_ms + lease_ms), &limit],
            )
            .await?
            .iter()
            .map(|r| r.try_get(0))
            .collect::<Result<_, _>>()?;
        let mut out = Vec::new();
        for k in keys {
            if let Some(row) = super::rooms::room(&**c, &k).await? {
                out.push(row);
            }
        }
        Ok(out)
    }

    /// Each of `rooms`' runner while its lease holds at `now_ms` (`None`:
    /// ended, failed, unknown, or its lease has run out).
    pub async fn runners(&self, rooms: &[String], now_ms: i64) -> Result<Vec<(String, Option<String>)>, StoreError> {
        let c = self.pool.get().await?;
        c.query(
            "SELECT room, CASE WHEN ended_ms IS NULL AND failed IS NULL AND lease_until_ms >= $2 THEN runner END \
             FROM rooms WHERE room = ANY($1)",
            &[&rooms, &now_ms],
        )
        .await?
        .iter()
        .map(|r| Ok((r.try_get(0)?, r.try_get(1)?)))
        .collect()
    }

    /// A sender of notifications on its own connection: messages to one
    /// channel arrive in the order they were sent.
    pub fn notifier(&self) -> Notifier {
        let (tx, rx) = mpsc::unbounded_channel();
        let failures = Arc::new(AtomicU64::new(0));
        tokio::spawn(run_notifier((*self.config).clone(), rx, Arc::clone(&failures)));
        Notifier { tx, id: study::ids::random_hex(4), seq: Arc::new(AtomicU64::new(0)), failures }
    }

    /// Listen on `channel` (letters, digits and `_`) on a connection of its own.
    pub async fn listen(&self, channel: &str) -> Result<Listener, StoreError> {
        if channel.is_empty() || !channel.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_') {
            return Err(StoreError::Address(format!("`{channel}` is not a channel name")));
        }
        let (client, mut conn) = self.config.connect(NoTls).await?;
        let (tx, rx) = mpsc::unbounded_channel();
        tokio::spawn(async move {
            let mut frames = Frames::default();
            let mut messages = futures_util::stream::poll_fn(move |cx| conn.poll_message(cx));
            while let Some(m) = messages.next().await {
                match m {
                    Ok(AsyncMessage::Notification(n)) => {
                        if let Some(text) = frames.push(n.payload())
                            && tx.send(text).is_err()
                        {
                            break;
                        }
                    }
                    Ok(_) => {}
                    Err(e) => {
                        tracing::warn!("the listening connection failed: {e}");
                        break;
                    }
                }
            }
        });
        client.batch_execute(&format!("LISTEN {channel}")).await?;
        Ok(Listener { _client: client, rx })
    }
}

async fn live_entries(c: &impl GenericClient, study: &str, live_after_ms: i64) -> Result<Vec<LobbyEntry>, StoreError> {
    c.query(
        "SELECT session, participant_id, pilot, forced, since_ms FROM lobby WHERE study = $1 AND seen_ms >= $2 \
         ORDER BY since_ms, session",
        &[&study, &live_after_ms],
    )
    .await?
    .iter()
    .map(|r| {
        Ok(LobbyEntry {
            session: r.try_get(0)?,
            participant_id: r.try_get(1)?,
            pilot: r.try_get(2)?,
            forced: r.try_get::<_, Option<&str>>(3)?.map(condition).transpose()?,
            since_ms: r.try_get(4)?,
        })
    })
    .collect()
}

/// Sends notifications (cheap to clone). A message longer than one
/// notification is sent as frames in one statement, so they arrive together.
#[derive(Clone)]
pub struct Notifier {
    tx: mpsc::UnboundedSender<(String, Vec<String>)>,
    id: String,
    seq: Arc<AtomicU64>,
    failures: Arc<AtomicU64>,
}

impl Notifier {
    /// Send `text` to `channel`'s listeners (dropped if nobody listens).
    pub fn send(&self, channel: &str, text: &str) {
        let seq = self.seq.fetch_add(1, Ordering::Relaxed);
        let _ = self.tx.send((channel.to_string(), frames(&self.id, seq, text)));
    }

    /// How many batches could not be sent (their messages are lost): a
    /// receiver that must see every message treats a change as a gap.
    pub fn failures(&self) -> u64 {
        self.failures.load(Ordering::Relaxed)
    }
}

/// `text` as frames `ID SEQ I N CHUNK`, each chunk at most [`FRAME`] bytes.
fn frames(id: &str, seq: u64, text: &str) -> Vec<String> {
    let mut chunks = Vec::new();
    let mut rest = text;
    while rest.len() > FRAME {
        let mut cut = FRAME;
        while !rest.is_char_boundary(cut) {
            cut -= 1;
        }
        chunks.push(&rest[..cut]);
        rest = &rest[cut..];
    }
    chunks.push(rest);
    let n = chunks.len();
    chunks.iter().enumerate().map(|(i, c)| format!("{id} {seq} {i} {n} {c}")).collect()
}

/// Frames put together again, per sender.
#[derive(Default)]
struct Frames {
    partial: HashMap<String, (u64, Vec<String>)>,
}

impl Frames {
    /// A frame; the whole message once its last frame came.
    fn push(&mut self, payload: &str) -> Option<String> {
        let mut it = payload.splitn(5, ' ');
        let (id, seq, i, n, chunk) = (it.next()?, it.next()?, it.next()?, it.next()?, it.next()?);
        let (seq, i, n): (u64, usize, usize) = (seq.parse().ok()?, i.parse().ok()?, n.parse().ok()?);
        if n == 1 && i == 0 {
            return Some(chunk.to_string());
        }
        let e = self.partial.entry(id.to_string()).or_insert_with(|| (seq, Vec::new()));
        if i == 0 || e.0 != seq || e.1.len() != i {
            *e = (seq, Vec::new());
            if i != 0 {
                return None; // a frame without its start: dropped
            }
        }
        e.1.push(chunk.to_string());
        if e.1.len() == n {
            let (_, parts) = self.partial.remove(id)?;
            return Some(parts.concat());
        }
        None
    }
}

async fn run_notifier(
    config: tokio_postgres::Config,
    mut rx: mpsc::UnboundedReceiver<(String, Vec<String>)>,
    failures: Arc<AtomicU64>,
) {
    let mut client: Option<tokio_postgres::Client> = None;
    while let Some(first) = rx.recv().await {
        let (mut channels, mut payloads) = (Vec::new(), Vec::new());
        let mut next = Some(first);
        while let Some((ch, fs)) = next.take() {
            for f in fs {
                channels.push(ch.clone());
                payloads.push(f);
            }
            if payloads.len() < 512 {
                next = rx.try_recv().ok();
            }
        }
        if client.as_ref().is_none_or(|c| c.is_closed()) {
            client = match super::schema::connect(&config).await {
                Ok(c) => Some(c),
                Err(e) => {
                    tracing::warn!("cannot connect to send notifications: {e}");
                    failures.fetch_add(1, Ordering::Relaxed);
                    tokio::time::sleep(Duration::from_millis(200)).await;
                    continue;
                }
            };
        }
        let c = client.as_ref().expect("just connected");
        // One statement: its notifications are delivered in this order, together.
        let sent = c
            .execute("SELECT pg_notify(c, p) FROM unnest($1::TEXT[], $2::TEXT[]) AS t(c, p)", &[&channels, &payloads])
            .await;
        if let Err(e) = sent {
            tracing::warn!("cannot send notifications: {e}");
            failures.fetch_add(1, Ordering::Relaxed);
            client = None;
        }
    }
}

/// Messages on a channel, in the order sent per sender; ends when the
/// listening connection fails (messages meanwhile are lost: listen again
/// and treat it as a gap).
pub struct Listener {
    _client: tokio_postgres::Client,
    rx: mpsc::UnboundedReceiver<String>,
}

impl Listener {
    /// The next message, `None` once the connection failed.
    pub async fn next(&mut self) -> Option<String> {
        self.rx.recv().await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_messages_go_in_frames_and_come_back_whole() {
        let text: String = (0..20_000).map(|i| if i % 7 == 0 { 'ü' } else { 'a' }).collect();
        let fs = frames("ab12", 9, &text);
        assert!(fs.len() > 2 && fs.iter().all(|f| f.len() < 8000), "{}", fs.len());
        let mut r = Frames::default();
        let mut whole = None;
        for f in &fs {
            assert!(whole.is_none());
            whole = r.push(f);
        }
        assert_eq!(whole.as_deref(), Some(text.as_str()));
        assert_eq!(r.push(&frames("ab12", 10, "short")[0]).as_deref(), Some("short"));
        // A message's frames interleaved with another sender's arrive whole too.
        let (a, b) = (frames("aaaa", 1, &text), frames("bbbb", 1, &text));
        let mut got = Vec::new();
        for (x, y) in a.iter().zip(&b) {
            got.extend(r.push(x));
            got.extend(r.push(y));
        }
        assert_eq!(got, vec![text.clone(), text.clone()]);
        // A frame without its start is dropped, never glued to another message.
        assert_eq!(r.push(&fs[1]), None);
        assert_eq!(r.push("garbage"), None);
    }
}
