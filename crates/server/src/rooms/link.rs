//! Where a participant's socket sends its seat's messages: to the room's
//! task on this instance, or (on a shared database) to the instance that
//! runs the room, through the relay. Either way the socket learns when the
//! link is gone (the room's task ended here, or the runner closed the
//! connection or lost its lease) and closes, so that the page reconnects
//! and finds the room's runner anew.

use std::sync::Arc;

use tokio::sync::{Notify, mpsc};

use super::relay::{Relay, Relayed};
use super::room::{Outbox, RoomMsg, Runner};

/// A seat's connection to its room.
pub(crate) enum RoomLink {
    /// The room's task here.
    Here(mpsc::UnboundedSender<RoomMsg>),
    /// The room runs on another instance.
    There {
        /// The relay.
        relay: Arc<Relay>,
        /// The runner's id.
        runner: String,
        /// The room key.
        room: String,
        /// Signalled when the link is gone.
        closed: Arc<Notify>,
    },
}

impl RoomLink {
    /// Join `seat` of `room` with connection `conn`, whose frames go to
    /// `tx`; `None` if the room's task has ended (or there is no relay to reach its runner).
    pub(crate) fn open(
        runner: Runner,
        relay: Option<&Arc<Relay>>,
        room: &str,
        seat: u32,
        conn: u64,
        tx: Outbox,
    ) -> Option<RoomLink> {
        match runner {
            Runner::Here(task) => {
                task.send(RoomMsg::Join { seat, conn, tx }).ok()?;
                Some(RoomLink::Here(task))
            }
            Runner::There(runner) => {
                let relay = Arc::clone(relay?);
                let closed = relay.join(&runner, room, seat, conn, tx);
                Some(RoomLink::There { relay, runner, room: room.to_string(), closed })
            }
        }
    }

    /// Send the seat's message (not `Join`: [`RoomLink::open`]); `Err` if
    /// the room's task here has ended.
    pub(crate) fn send(&self, m: RoomMsg) -> Result<(), ()> {
        match self {
            RoomLink::Here(task) => task.send(m).map_err(drop),
            RoomLink::There { relay, runner, room, .. } => {
                let relayed = match m {
                    RoomMsg::Join { .. } | RoomMsg::Stop => return Ok(()),
                    RoomMsg::Leave { seat, conn } => {
                        relay.forget(conn);
                        Relayed::Leave { room: room.clone(), seat, conn, from: relay.me().to_string() }
                    }
                    RoomMsg::Ready { seat } => Relayed::Ready { room: room.clone(), seat },
                    RoomMsg::Move { seat, conn, round, input, claimed } => Relayed::Move {
                        room: room.clone(),
                        seat,
                        conn,
                        round,
                        input,
                        claimed,
                        from: relay.me().to_string(),
                    },
                };
                relay.send(runner, &relayed);
                Ok(())
            }
        }
    }

    /// Resolves once the link is gone.
    pub(crate) async fn closed(&self) {
        match self {
            RoomLink::Here(task) => task.closed().await,
            RoomLink::There { closed, .. } => closed.notified().await,
        }
    }
}
