//! The channel between instances on a shared database: a participant's
//! socket may be on another instance than its room's runner (a load
//! balancer sends each request anywhere). That instance keeps the socket
//! and relays the seat's messages to the runner, and the runner relays the
//! seat's frames back, as PostgreSQL notifications on each instance's own
//! channel (`adviser_<instance>`; one sending connection per instance, so
//! a seat's frames arrive in order).
//!
//! What can go wrong is made into a reconnect, which the page does anyway:
//! a runner that dies or loses its lease, a listening connection that
//! fails (whatever came meanwhile is lost), a join nobody answered. The
//! relayed connection is closed, the page connects again, and the seat
//! gets the whole state from whoever runs the room then.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tokio::sync::{Notify, mpsc};
use tokio::time::Instant;

use super::room::{Outbox, RoomMsg, Runner};

/// A relayed connection's join that no frame answered within this long is taken for lost.
const JOIN_ANSWERED_WITHIN: Duration = Duration::from_secs(3);

/// A message between instances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "k", rename_all = "snake_case")]
pub enum Relayed {
    /// To the runner: a connection (on instance `from`) for `seat`.
    Join {
        /// Room key.
        room: String,
        /// Seat.
        seat: u32,
        /// The connection's id (unique over instances).
        conn: u64,
        /// The connection's instance.
        from: String,
    },
    /// To the runner: the connection closed.
    Leave {
        /// Room key.
        room: String,
        /// Seat.
        seat: u32,
        /// The connection.
        conn: u64,
        /// The connection's instance.
        from: String,
    },
    /// To the runner: the seat is ready.
    Ready {
        /// Room key.
        room: String,
        /// Seat.
        seat: u32,
    },
    /// To the runner: a move.
    Move {
        /// Room key.
        room: String,
        /// Seat.
        seat: u32,
        /// The connection.
        conn: u64,
        /// The round it is for.
        round: u32,
        /// The input's name.
        input: String,
        /// The seat the client named.
        claimed: Option<u32>,
        /// The connection's instance.
        from: String,
    },
    /// To the connection's instance: a frame for the connection.
    Out {
        /// The connection.
        conn: u64,
        /// The frame.
        text: String,
    },
    /// To the connection's instance: the runner is done with the connection (close it).
    Close {
        /// The connection.
        conn: u64,
    },
}

/// What the relay needs of this instance's rooms.
pub(crate) trait RoomsHere: Send + Sync + 'static {
    /// The task of a room running here.
    fn local(&self, room: &str) -> Option<mpsc::UnboundedSender<RoomMsg>>;
    /// Who runs a room (taking its lease if it is free, as a socket here would).
    fn runner(&self, room: &str) -> impl Future<Output = Result<Option<Runner>, store::StoreError>> + Send;
}

/// The notification channel of instance `id`.
pub fn channel(id: &str) -> String {
    format!("adviser_{id}")
}

/// A socket here whose room another instance runs.
struct RemoteConn {
    tx: Outbox,
    closed: Arc<Notify>,
    room: String,
    runner: String,
    joined: Instant,
    heard: bool,
}

/// This instance's end of the channel.
pub struct Relay {
    me: String,
    notifier: store::Notifier,
    /// Sockets here whose rooms other instances run, by connection.
    remote: Mutex<HashMap<u64, RemoteConn>>,
    /// Other instances' connections to rooms run here: connection -> its instance.
    served: Mutex<HashMap<u64, String>>,
    /// The notifier's failures when last looked at.
    failures: Mutex<u64>,
}

impl Relay {
    /// This instance's relay, sending with `notifier`.
    pub fn new(notifier: store::Notifier, me: &str) -> Relay {
        Relay {
            me: me.to_string(),
            notifier,
            remote: Mutex::new(HashMap::new()),
            served: Mutex::new(HashMap::new()),
            failures: Mutex::new(0),
        }
    }

    /// This instance's id.
    pub fn me(&self) -> &str {
        &self.me
    }

    /// Send `m` to instance `to`.
    pub(crate) fn send(&self, to: &str, m: &Relayed) {
        self.notifier.send(&channel(to), &serde_json::to_string(m).expect("relayed messages serialise"));
    }

    /// Relay connection `conn` (frames to `tx`) for `seat` of `room` to its
    /// runner; what is signalled when the link is gone.
    pub(crate) fn join(&self, runner: &str, room: &str, seat: u32, conn: u64, tx: Outbox) -> Arc<Notify> {
        let closed = Arc::new(Notify::new());
        self.remote.lock().expect("relay").insert(
            conn,
            RemoteConn {
                tx,
                closed: Arc::clone(&closed),
                room: room.to_string(),
                runner: runner.to_string(),
                joined: Instant::now(),
                heard: false,
            },
        );
        self.send(runner, &Relayed::Join { room: room.to_string(), seat, conn, from: self.me.clone() });
        closed
    }

    /// The socket of `conn` closed by itself.
    pub(crate) fn forget(&self, conn: u64) {
        self.remote.lock().expect("relay").remove(&conn);
    }

    fn close(&self, conn: u64) {
        if let Some(c) = self.remote.lock().expect("relay").remove(&conn) {
            c.closed.notify_one();
        }
    }

    /// Relayed connections here, by room: the runner each was joined to.
    pub(crate) fn remote_rooms(&self) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> =
            self.remote.lock().expect("relay").values().map(|c| (c.room.clone(), c.runner.clone())).collect();
        v.sort();
        v.dedup();
        v
    }

    /// Close the relayed connections here whose room's runner is not
    /// `runners` says (it died, lost its lease, or the room ended), and
    /// those whose join no frame answered.
    pub(crate) fn close_stale(&self, runners: &[(String, Option<String>)]) -> u32 {
        let stale: Vec<u64> = self
            .remote
            .lock()
            .expect("relay")
            .iter()
            .filter(|(_, c)| {
                let now = runners.iter().find(|(r, _)| *r == c.room).and_then(|(_, x)| x.as_deref());
                now != Some(c.runner.as_str()) || (!c.heard && c.joined.elapsed() > JOIN_ANSWERED_WITHIN)
            })
            .map(|(&k, _)| k)
            .collect();
        for &c in &stale {
            self.close(c);
        }
        stale.len() as u32
    }

    /// Messages may have been lost (the listening connection failed, or a
    /// batch could not be sent): every relayed connection, both ways, starts again.
    pub(crate) fn close_all(&self) {
        let conns: Vec<u64> = self.remote.lock().expect("relay").keys().copied().collect();
        for c in conns {
            self.close(c);
        }
        let served: Vec<(u64, String)> = self.served.lock().expect("relay").drain().collect();
        for (conn, from) in served {
            self.send(&from, &Relayed::Close { conn });
        }
    }

    /// Whether sending failed since the last look (then [`Relay::close_all`]).
    pub(crate) fn lost_sends(&self) -> bool {
        let now = self.notifier.failures();
        let mut seen = self.failures.lock().expect("relay");
        let lost = now != *seen;
        *seen = now;
        lost
    }

    /// Act on a message from another instance.
    async fn deliver<R: RoomsHere>(self: &Arc<Self>, rooms: &Arc<R>, m: Relayed) {
        match m {
            Relayed::Join { room, seat, conn, from } => {
                // Starting a room from its log may take a while: the other messages go on meanwhile.
                let (relay, rooms) = (Arc::clone(self), Arc::clone(rooms));
                tokio::spawn(async move { relay.serve(&rooms, room, seat, conn, from).await });
            }
            Relayed::Leave { room, seat, conn, .. } => {
                self.served.lock().expect("relay").remove(&conn);
                if let Some(task) = rooms.local(&room) {
                    let _ = task.send(RoomMsg::Leave { seat, conn });
                }
            }
            Relayed::Ready { room, seat } => {
                if let Some(task) = rooms.local(&room) {
                    let _ = task.send(RoomMsg::Ready { seat });
                }
            }
            Relayed::Move { room, seat, conn, round, input, claimed, from } => match rooms.local(&room) {
                Some(task) => {
                    let _ = task.send(RoomMsg::Move { seat, conn, round, input, claimed });
                }
                None => self.send(&from, &Relayed::Close { conn }),
            },
            Relayed::Out { conn, text } => {
                if let Some(c) = self.remote.lock().expect("relay").get_mut(&conn) {
                    c.heard = true;
                    let _ = c.tx.send(text.into());
                }
            }
            Relayed::Close { conn } => self.close(conn),
        }
    }

    /// Join another instance's connection to a room run here; its frames
    /// go back as `Out`, and `Close` once the room is done with it.
    async fn serve<R: RoomsHere>(self: Arc<Self>, rooms: &Arc<R>, room: String, seat: u32, conn: u64, from: String) {
        let task = match rooms.runner(&room).await {
            Ok(Some(Runner::Here(task))) => task,
            _ => return self.send(&from, &Relayed::Close { conn }),
        };
        let (tx, mut rx) = mpsc::unbounded_channel::<Arc<str>>();
        self.served.lock().expect("relay").insert(conn, from.clone());
        if task.send(RoomMsg::Join { seat, conn, tx }).is_err() {
            self.served.lock().expect("relay").remove(&conn);
            return self.send(&from, &Relayed::Close { conn });
        }
        tokio::spawn(async move {
            while let Some(t) = rx.recv().await {
                self.send(&from, &Relayed::Out { conn, text: t.to_string() });
            }
            // The room let go of the connection (a newer one took the seat, or the room's task ended).
            if self.served.lock().expect("relay").remove(&conn).is_some() {
                self.send(&from, &Relayed::Close { conn });
            }
        });
    }
}

/// Listen on this instance's channel and act on every message, for as long
/// as the server runs; a failed listening connection is listened again.
pub(crate) async fn run_relay<R: RoomsHere>(rooms: Arc<R>, relay: Arc<Relay>, pg: store::PgStore) {
    loop {
        match pg.listen(&channel(relay.me())).await {
            Ok(mut l) => {
                while let Some(text) = l.next().await {
                    match serde_json::from_str::<Relayed>(&text) {
                        Ok(m) => relay.deliver(&rooms, m).await,
                        Err(e) => tracing::warn!("a relayed message that cannot be read: {e}"),
                    }
                }
                tracing::warn!("the relay's listening connection failed; listening again");
            }
            Err(e) => tracing::warn!("cannot listen for other instances' messages: {e}"),
        }
        relay.close_all();
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relayed_messages_read_back_as_sent() {
        let ms = [
            Relayed::Join { room: "r".into(), seat: 1, conn: u64::MAX - 3, from: "ab".into() },
            Relayed::Move {
                room: "r".into(),
                seat: 0,
                conn: 7,
                round: 12,
                input: "left".into(),
                claimed: None,
                from: "cd".into(),
            },
            Relayed::Out { conn: 7, text: "{\"type\":\"round\",\"x\":\"ü\"}".into() },
            Relayed::Close { conn: 7 },
        ];
        for m in ms {
            let text = serde_json::to_string(&m).unwrap();
            assert_eq!(serde_json::from_str::<Relayed>(&text).unwrap(), m, "{text}");
        }
    }
}
