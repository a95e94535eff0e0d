//! Rooms: studies with several humans per game (`humans = 2` in the study
//! file). Participants who have read the instructions wait in the lobby and
//! are matched by arrival; a participant unmatched after `lobby_timeout_s`
//! plays with simulated partners. Each room is one task ([`room::Room`])
//! that runs the kitchen's rounds, server-authoritative, and commits each
//! round before it is broadcast. Clients talk to it over one WebSocket
//! (`GET /api/room/socket?session=KEY`, [`socket`]).
//!
//! On PostgreSQL several instances serve one study ([`shared`]): the
//! lobby is the database's, each room is run by the one instance holding
//! its lease, and a participant whose socket is on another instance plays
//! through that instance ([`relay`]).
//!
//! **Invariant:** a room's stored log is a crowd log that `adviser replay`
//! replays; every round a client was shown is in it.

mod coord;
mod ctx;
mod link;
mod pick;
pub mod relay;
pub mod room;
pub mod shared;
pub mod socket;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::{mpsc, oneshot};
use tokio::time::Instant;

pub use self::ctx::{RoomCtx, room_options};
use self::room::{Room, RoomMsg, Runner};
use study::ids::{now_ms, random_hex, random_u64};
use study::rows::{NewRoom, RoomCreated, RoomRow, SeatRow, SessionRow};

/// Where a waiting participant is sent once matched: the room key and seat.
type Matched = oneshot::Sender<(String, u32)>;

struct Waiting {
    session: String,
    participant_id: String,
    pilot: bool,
    forced: Option<kitchen::Condition>,
    since: Instant,
    /// `since` as Unix ms (the shared lobby's first arrival).
    since_ms: i64,
    conn: u64,
    tx: Option<Matched>,
    status: room::Outbox,
}

/// A room task this instance runs.
struct RunningRoom {
    tx: mpsc::UnboundedSender<RoomMsg>,
    /// The room's row id (its lease is renewed by id).
    rid: i64,
}

/// The room tasks this instance runs, by room key.
type Running = Arc<Mutex<HashMap<String, RunningRoom>>>;

/// The rooms of a study and its lobby.
pub struct Rooms {
    /// What the rooms need of the server.
    pub ctx: Arc<RoomCtx>,
    lobby: Mutex<Vec<Waiting>>,
    running: Running,
    /// Serialises matching (one room created at a time per instance).
    matching: tokio::sync::Mutex<()>,
    /// On a shared database: the database's lobby and leases, and the relay to other instances.
    shared: Option<coord::Shared>,
}

impl Rooms {
    /// The rooms of a study with room rules (on a shared database, with
    /// `ctx.instance` set, matched and run with the other instances).
    pub fn new(ctx: RoomCtx) -> Rooms {
        let shared = match (ctx.store.coordination(), &ctx.instance) {
            (Some(pg), Some(me)) => Some(coord::Shared::new(pg.clone(), me)),
            _ => None,
        };
        Rooms {
            ctx: Arc::new(ctx),
            lobby: Mutex::new(Vec::new()),
            running: Arc::new(Mutex::new(HashMap::new())),
            matching: tokio::sync::Mutex::new(()),
            shared,
        }
    }

    /// The task of a room this instance runs now.
    fn local(&self, room_key: &str) -> Option<mpsc::UnboundedSender<RoomMsg>> {
        self.running.lock().expect("rooms").get(room_key).map(|r| r.tx.clone())
    }

    /// Participants waiting in this instance's lobby.
    pub fn waiting(&self) -> u32 {
        self.lobby.lock().expect("lobby").len() as u32
    }

    /// Rooms this instance runs now.
    pub fn running(&self) -> u32 {
        self.running.lock().expect("rooms").len() as u32
    }

    /// Who runs a stored room: this instance (its task, started from the
    /// stored log if it was not running here), another instance holding
    /// its lease (on a shared database), or nobody (`None`: it has ended,
    /// failed or is unknown).
    pub(crate) async fn task(&self, room_key: &str) -> Result<Option<Runner>, store::StoreError> {
        if let Some(tx) = self.local(room_key) {
            return Ok(Some(Runner::Here(tx)));
        }
        let _one = self.matching.lock().await;
        if let Some(tx) = self.local(room_key) {
            return Ok(Some(Runner::Here(tx)));
        }
        let row = match &self.shared {
            Some(sh) => match sh.claim(room_key).await? {
                study::rows::Claim::Claimed(row) => row,
                study::rows::Claim::Held { runner } => return Ok(Some(Runner::There(runner))),
                study::rows::Claim::Closed => return Ok(None),
            },
            None => match self.ctx.store.room(room_key).await? {
                Some(row) => row,
                None => return Ok(None),
            },
        };
        Ok(self.start_stored(row).await?.map(Runner::Here))
    }

    /// Start a stored room's task from its log (this instance runs it);
    /// a log that does not replay marks the room failed.
    async fn start_stored(&self, row: RoomRow) -> Result<Option<mpsc::UnboundedSender<RoomMsg>>, store::StoreError> {
        if row.ended_ms.is_some() || row.failed.is_some() {
            return Ok(None);
        }
        let room_key = row.room.clone();
        let lines = self.ctx.store.room_lines(row.id).await?;
        let resumed = match room::crowd_for(&self.ctx, &row).await {
            Ok(crowd) => Room::resume(Arc::clone(&self.ctx), crowd, row, &lines),
            Err(e) => Err(e),
        };
        match resumed {
            Ok(room) => Ok(Some(self.spawn(&room_key, room))),
            Err(e) => {
                // It cannot go on: the room is marked failed and its
                // participants' sessions end with the study's code for it.
                tracing::error!("{e}");
                let code = self.ctx.room_failed.as_ref().map(|c| c.code(&study::ids::fresh_code()));
                let ended = self.ctx.store.fail_room(&room_key, &e.to_string(), code, now_ms()).await?;
                tracing::error!("room {room_key} marked failed; {ended} participant session(s) ended as room-failed");
                Ok(None)
            }
        }
    }

    /// The sessions waiting in this instance's lobby.
    fn waiting_sessions(&self) -> Vec<String> {
        self.lobby.lock().expect("lobby").iter().map(|w| w.session.clone()).collect()
    }

    fn spawn(&self, key: &str, room: Room) -> mpsc::UnboundedSender<RoomMsg> {
        let (tx, rx) = mpsc::unbounded_channel();
        let rid = room.rid();
        self.running.lock().expect("rooms").insert(key.to_string(), RunningRoom { tx: tx.clone(), rid });
        let (running, key) = (Arc::clone(&self.running), key.to_string());
        tokio::spawn(async move {
            room.run(rx).await;
            running.lock().expect("rooms").remove(&key);
        });
        tx
    }

    /// Every unfinished room of the study, started again from its stored
    /// log (after a restart); on a shared database, those whose lease has
    /// run out (the others' runners are alive).
    pub async fn resume_all(&self) -> Result<u32, store::StoreError> {
        if self.shared.is_some() {
            return self.take_expired().await;
        }
        let mut n = 0;
        for row in self.ctx.store.rooms(&self.ctx.study, true).await? {
            if self.task(&row.room).await?.is_some() {
                n += 1;
            }
        }
        Ok(n)
    }

    /// Put a participant in the lobby (again, keeping the time it arrived
    /// when it reconnects); `rx` says where it was seated.
    pub(crate) fn wait(&self, row: &SessionRow, conn: u64, status: room::Outbox) -> oneshot::Receiver<(String, u32)> {
        let (tx, rx) = oneshot::channel();
        let mut lobby = self.lobby.lock().expect("lobby");
        let since = match lobby.iter().position(|w| w.session == row.session) {
            Some(i) => lobby.remove(i).since,
            None => Instant::now(),
        };
        let since_ms = now_ms() - since.elapsed().as_millis() as i64;
        lobby.push(Waiting {
            session: row.session.clone(),
            participant_id: row.participant_id.clone(),
            pilot: row.pilot,
            forced: row.pilot.then_some(row.condition),
            since,
            since_ms,
            conn,
            tx: Some(tx),
            status,
        });
        lobby.sort_by_key(|w| w.since);
        rx
    }

    /// A lobby connection closed: the participant leaves the lobby (unless a newer connection took its place).
    pub(crate) fn left(&self, session: &str, conn: u64) {
        let mut lobby = self.lobby.lock().expect("lobby");
        let before = lobby.len();
        lobby.retain(|w| !(w.session == session && w.conn == conn));
        if let (Some(sh), true) = (&self.shared, lobby.len() < before) {
            sh.leave(session);
        }
    }

    /// Match waiting participants into rooms: the first `humans` by
    /// arrival (pilots only with pilots of the same condition), and anyone
    /// past the lobby timeout with simulated partners. Tells everyone still
    /// waiting how many wait and for how long.
    pub async fn match_waiting(&self) {
        if self.shared.is_some() {
            return self.match_shared().await;
        }
        let _one = self.matching.lock().await;
        let k = self.ctx.rules.humans as usize;
        let timeout = Duration::from_secs(self.ctx.rules.lobby_timeout_s as u64);
        loop {
            let group: Vec<Waiting> = {
                let mut lobby = self.lobby.lock().expect("lobby");
                lobby.retain(|w| !w.status.is_closed());
                let now = Instant::now();
                let pick = pick::group(&lobby, k, |w| (w.pilot, w.forced), |w| now.duration_since(w.since) >= timeout);
                let Some(idx) = pick else { break };
                let mut out = Vec::new();
                for &j in idx.iter().rev() {
                    out.push(lobby.remove(j));
                }
                out.reverse();
                out
            };
            if let Err(e) = self.form(group).await {
                tracing::error!("cannot form a room: {e}");
                break;
            }
        }
        let lobby = self.lobby.lock().expect("lobby");
        let now = Instant::now();
        for w in lobby.iter() {
            let waiting = lobby.iter().filter(|o| o.pilot == w.pilot && o.forced == w.forced).count() as u32;
            w.tell(waiting, now.duration_since(w.since).as_millis() as u64, timeout);
        }
    }

    /// A new room's row for `members` (session, participant id) in seat
    /// order, simulated seats for the missing.
    fn new_room(&self, members: &[(String, String)], forced: Option<kitchen::Condition>, pilot: bool) -> NewRoom {
        let k = self.ctx.rules.humans as usize;
        let room_key = random_hex(16);
        let mut seats: Vec<SeatRow> = members
            .iter()
            .enumerate()
            .map(|(i, (session, pid))| SeatRow {
                seat: i as u32,
                session: Some(session.clone()),
                participant_id: pid.clone(),
            })
            .collect();
        for i in seats.len()..k {
            seats.push(SeatRow {
                seat: i as u32,
                session: None,
                participant_id: format!("sim-{}-{}", &room_key[..8], i + 1),
            });
        }
        NewRoom {
            room: room_key,
            study: self.ctx.study.clone(),
            conditions: self.ctx.conditions.clone(),
            forced,
            tie_break: random_u64(),
            seed: random_u64(),
            seats,
            pilot,
            now_ms: now_ms(),
            tables_hash: self.ctx.versions.current().hash().to_string(),
        }
    }

    /// Create a room for `group` (simulated seats for the missing), start its task, tell each where it sits.
    async fn form(&self, mut group: Vec<Waiting>) -> Result<(), store::StoreError> {
        let members: Vec<(String, String)> =
            group.iter().map(|w| (w.session.clone(), w.participant_id.clone())).collect();
        let new = self.new_room(&members, group[0].forced, group[0].pilot);
        let room_key = new.room.clone();
        match self.ctx.store.create_room(new).await {
            Ok(RoomCreated::New(row)) => {
                let crowd =
                    room::crowd_for(&self.ctx, &row).await.map_err(|e| store::StoreError::Corrupt(e.to_string()))?;
                let room = Room::resume(Arc::clone(&self.ctx), crowd, row.clone(), &[])
                    .map_err(|e| store::StoreError::Corrupt(e.to_string()))?;
                self.spawn(&room_key, room);
                for (i, w) in group.iter_mut().enumerate() {
                    if let Some(tx) = w.tx.take() {
                        let _ = tx.send((room_key.clone(), i as u32));
                    }
                }
                Ok(())
            }
            Ok(RoomCreated::Refused(session)) => {
                // That one is seated or gone; the others wait on (first in line again).
                let mut lobby = self.lobby.lock().expect("lobby");
                for w in group.into_iter().filter(|w| w.session != session) {
                    lobby.push(w);
                }
                lobby.sort_by_key(|w| w.since);
                Ok(())
            }
            Err(e) => {
                let mut lobby = self.lobby.lock().expect("lobby");
                lobby.extend(group);
                lobby.sort_by_key(|w| w.since);
                Err(e)
            }
        }
    }
}

/// How often the lobby's waiting participants are marked as seen, so that
/// one who waits long keeps counting toward balance and `max_participants`
/// (an unstarted session stops counting `unstarted_expire_s` after it was
/// last seen).
const TOUCH_EVERY: Duration = Duration::from_secs(30);

impl Waiting {
    /// Tell the participant how many wait (of its kind) and for how long.
    fn tell(&self, waiting: u32, waited_ms: u64, timeout: Duration) {
        let msg = room_wire::ServerMsg::Lobby { waiting, waited_ms, timeout_ms: timeout.as_millis() as u64 };
        let _ = self.status.send(msg.text().into());
    }
}

/// Match the lobby four times a second (and tell the waiting how long they
/// have waited); mark the waiting as seen every [`TOUCH_EVERY`].
pub async fn run_lobby(rooms: Arc<Rooms>) {
    let mut every = tokio::time::interval(Duration::from_millis(250));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut touched = Instant::now();
    loop {
        every.tick().await;
        rooms.match_waiting().await;
        if touched.elapsed() >= TOUCH_EVERY {
            touched = Instant::now();
            let waiting = rooms.waiting_sessions();
            if !waiting.is_empty()
                && let Err(e) = rooms.ctx.store.touch(waiting, now_ms()).await
            {
                tracing::warn!("cannot mark the lobby's participants as seen: {e}");
            }
        }
    }
}
