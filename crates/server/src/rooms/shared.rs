//! Rooms on a shared database (PostgreSQL, several instances): the lobby
//! is the database's, so participants waiting on any instance are matched
//! together, and each room is run by the one instance holding its lease.
//!
//! - **Lobby.** Each instance keeps its waiting participants' rows fresh
//!   four times a second; whichever instance matches (one at a time, under
//!   an advisory lock) takes rows from every instance, creates the rooms
//!   and runs them. The others learn their participants' seats from the
//!   database on their next look.
//! - **Leases.** A runner renews its rooms' leases every second
//!   ([`LEASE_MS`] each); a runner that cannot renew stops the room (its
//!   appends would be refused anyway). Every instance takes over rooms
//!   whose lease ran out, `FOR UPDATE SKIP LOCKED`, and resumes them from
//!   their stored logs: after a kill -9, within [`LEASE_MS`] and a second.
//! - **Relay.** A socket here whose room runs elsewhere goes through
//!   [`super::relay`]; it is closed (and the page reconnects) when its
//!   runner is not the lease's any more.
//!
//! **Invariant:** no round is stored twice or lost: a room has one runner
//! at a time, and its appends hold only under its lease.

use std::sync::Arc;
use std::time::Duration;

use study::ids::now_ms;
use study::rows::LobbyEntry;

use super::coord::{LEASE_MS, LIVE_MS, TAKE_PER_SECOND};
use super::relay::{Relay, RoomsHere, run_relay};
use super::room::{Room, RoomMsg, Runner, crowd_for};
use super::{Rooms, pick};

fn kind(e: &LobbyEntry) -> (bool, Option<kitchen::Condition>) {
    (e.pilot, e.forced)
}

impl Rooms {
    /// The relay, on a shared database.
    pub(crate) fn relay(&self) -> Option<&Arc<Relay>> {
        self.shared.as_ref().map(|s| &s.relay)
    }

    /// One look at the database's lobby: hand this instance's waiting
    /// participants the seats other instances gave them, keep the rest
    /// fresh, match (if a group can be matched and no other instance is
    /// matching), and tell the waiting how many wait in all.
    pub(super) async fn match_shared(&self) {
        let Some(sh) = &self.shared else { return };
        let _one = self.matching.lock().await;
        let sessions: Vec<String> = {
            let mut lobby = self.lobby.lock().expect("lobby");
            lobby.retain(|w| !w.status.is_closed());
            lobby.iter().map(|w| w.session.clone()).collect()
        };
        if sessions.is_empty() {
            return;
        }
        match sh.pg.seated(&sessions).await {
            Ok(seated) => {
                for (session, room, seat) in seated {
                    self.seat_waiting(&session, &room, seat);
                }
            }
            Err(e) => return tracing::warn!("cannot read the lobby: {e}"),
        }
        let mine: Vec<LobbyEntry> = self
            .lobby
            .lock()
            .expect("lobby")
            .iter()
            .map(|w| LobbyEntry {
                session: w.session.clone(),
                participant_id: w.participant_id.clone(),
                pilot: w.pilot,
                forced: w.forced,
                since_ms: w.since_ms,
            })
            .collect();
        if mine.is_empty() {
            return;
        }
        let now = now_ms();
        let live_after = now - LIVE_MS;
        let mut entries = match sh.pg.lobby_refresh(&self.ctx.study, &sh.me, &mine, now, live_after).await {
            Ok(e) => e,
            Err(e) => return tracing::warn!("cannot keep the lobby fresh: {e}"),
        };
        let k = self.ctx.rules.humans as usize;
        let timeout_ms = self.ctx.rules.lobby_timeout_s as i64 * 1000;
        let long = |e: &LobbyEntry| now - e.since_ms >= timeout_ms;
        if pick::group(&entries, k, kind, long).is_some() {
            let made = sh
                .pg
                .lobby_match(&self.ctx.study, &sh.me, live_after, now, LEASE_MS, |all| {
                    pick::groups(all, k, kind, long)
                        .into_iter()
                        .map(|g| {
                            let members: Vec<(String, String)> =
                                g.iter().map(|&i| (all[i].session.clone(), all[i].participant_id.clone())).collect();
                            self.new_room(&members, all[g[0]].forced, all[g[0]].pilot)
                        })
                        .collect()
                })
                .await;
            match made {
                Ok(rows) => {
                    for row in rows {
                        let key = row.room.clone();
                        let seats: Vec<(String, u32)> =
                            row.seats.iter().filter_map(|s| s.session.clone().map(|k| (k, s.seat))).collect();
                        let resumed = match crowd_for(&self.ctx, &row).await {
                            Ok(crowd) => Room::resume(Arc::clone(&self.ctx), crowd, row, &[]),
                            Err(e) => Err(e),
                        };
                        match resumed {
                            Ok(room) => {
                                self.spawn(&key, room);
                            }
                            Err(e) => tracing::error!("a new room cannot start: {e}"),
                        }
                        entries.retain(|e| !seats.iter().any(|(s, _)| *s == e.session));
                        for (session, seat) in seats {
                            self.seat_waiting(&session, &key, seat);
                        }
                    }
                }
                Err(e) => tracing::error!("cannot match the lobby: {e}"),
            }
        }
        let timeout = Duration::from_millis(timeout_ms as u64);
        let lobby = self.lobby.lock().expect("lobby");
        for w in lobby.iter() {
            let waiting = entries.iter().filter(|e| kind(e) == (w.pilot, w.forced)).count().max(1) as u32;
            let since = entries.iter().find(|e| e.session == w.session).map_or(w.since_ms, |e| e.since_ms);
            w.tell(waiting, (now - since).max(0) as u64, timeout);
        }
    }

    /// A waiting participant here was given `seat` of `room`.
    fn seat_waiting(&self, session: &str, room: &str, seat: u32) {
        let mut lobby = self.lobby.lock().expect("lobby");
        if let Some(i) = lobby.iter().position(|w| w.session == session) {
            let mut w = lobby.remove(i);
            if let Some(tx) = w.tx.take() {
                let _ = tx.send((room.to_string(), seat));
            }
        }
    }

    /// Take over the study's rooms whose lease ran out and resume them from
    /// their logs; how many.
    pub(super) async fn take_expired(&self) -> Result<u32, store::StoreError> {
        let Some(sh) = &self.shared else { return Ok(0) };
        let _one = self.matching.lock().await;
        let rows = sh.pg.take_expired(&self.ctx.study, &sh.me, now_ms(), LEASE_MS, TAKE_PER_SECOND).await?;
        let mut n = 0;
        for row in rows {
            if self.local(&row.room).is_some() {
                continue;
            }
            let key = row.room.clone();
            if self.start_stored(row).await?.is_some() {
                tracing::info!("took over room {key} (its runner's lease ran out)");
                n += 1;
            }
        }
        Ok(n)
    }

    /// Renew the leases of the rooms run here; stop those whose lease another instance took.
    async fn renew(&self) -> Result<(), store::StoreError> {
        let Some(sh) = &self.shared else { return Ok(()) };
        let mine: Vec<(String, i64)> =
            self.running.lock().expect("rooms").iter().map(|(k, r)| (k.clone(), r.rid)).collect();
        if mine.is_empty() {
            return Ok(());
        }
        let rids: Vec<i64> = mine.iter().map(|m| m.1).collect();
        let kept = sh.pg.renew_leases(&sh.me, &rids, now_ms(), LEASE_MS).await?;
        for (key, rid) in mine.iter().filter(|m| !kept.contains(&m.1)) {
            if let Some(task) = self.local(key) {
                tracing::warn!("room {key} (row {rid}): its lease is another instance's now; it stops here");
                let _ = task.send(RoomMsg::Stop);
            }
        }
        Ok(())
    }

    /// Close relayed sockets whose runner is not the lease's any more.
    async fn check_relayed(&self) -> Result<(), store::StoreError> {
        let Some(sh) = &self.shared else { return Ok(()) };
        if sh.relay.lost_sends() {
            tracing::warn!("relayed messages could not be sent; every relayed connection starts again");
            sh.relay.close_all();
        }
        let rooms: Vec<String> = sh.relay.remote_rooms().into_iter().map(|(r, _)| r).collect();
        if rooms.is_empty() {
            return Ok(());
        }
        let runners = sh.pg.runners(&rooms, now_ms()).await?;
        let closed = sh.relay.close_stale(&runners);
        if closed > 0 {
            tracing::info!("closed {closed} relayed connection(s) whose room's runner changed");
        }
        Ok(())
    }

    /// The row ids of the rooms run here.
    fn running_rids(&self) -> Vec<i64> {
        self.running.lock().expect("rooms").values().map(|r| r.rid).collect()
    }

    /// Give up the leases of every room run here now (the process is about
    /// to stop: the other instances take the rooms at their next look).
    pub async fn release_all(&self) {
        self.release(Vec::new()).await;
    }

    /// Give up the leases of rooms `rids` (the server stops).
    async fn release(&self, mut rids: Vec<i64>) {
        let Some(sh) = &self.shared else { return };
        rids.extend(self.running_rids());
        rids.sort_unstable();
        rids.dedup();
        if !rids.is_empty()
            && let Err(e) = sh.pg.release_leases(&sh.me, &rids).await
        {
            tracing::warn!("cannot give up the rooms' leases: {e}");
        }
    }
}

/// On a shared database, for as long as the server runs: listen for other
/// instances' messages, and every second renew this instance's leases,
/// take over rooms whose lease ran out, and close relayed sockets whose
/// runner changed. When the server stops, the leases are given up.
pub async fn run_leases(rooms: Arc<Rooms>, mut stop: tokio::sync::watch::Receiver<bool>) {
    let Some(sh) = &rooms.shared else { return };
    let relay = tokio::spawn(run_relay(Arc::clone(&rooms), Arc::clone(&sh.relay), sh.pg.clone()));
    let mut every = tokio::time::interval(Duration::from_secs(1));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // The rooms' tasks end by themselves when the server stops: their ids are kept from the last look.
    let mut held;
    loop {
        held = rooms.running_rids();
        tokio::select! {
            _ = every.tick() => {}
            _ = async { stop.wait_for(|s| *s).await.is_ok() } => break,
        }
        if let Err(e) = rooms.renew().await {
            tracing::warn!("cannot renew the rooms' leases: {e}");
        }
        if let Err(e) = rooms.take_expired().await {
            tracing::warn!("cannot take over rooms: {e}");
        }
        if let Err(e) = rooms.check_relayed().await {
            tracing::warn!("cannot check the relayed rooms' runners: {e}");
        }
    }
    relay.abort();
    rooms.release(held).await;
}

impl RoomsHere for Rooms {
    fn local(&self, room: &str) -> Option<tokio::sync::mpsc::UnboundedSender<RoomMsg>> {
        Rooms::local(self, room)
    }

    fn runner(&self, room: &str) -> impl Future<Output = Result<Option<Runner>, store::StoreError>> + Send {
        self.task(room)
    }
}
