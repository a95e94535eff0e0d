//! The room's WebSocket (`GET /api/room/socket?session=KEY`): the session
//! key is the participant's credential. A participant without a seat waits
//! in the lobby; one with a seat joins its room (the same seat after a
//! reload or a dropped connection, with the full state). Every refused
//! message is answered with a stable code; nothing a client sends can stop
//! a room.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::response::Response;
use futures_util::stream::SplitStream;
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use tokio::sync::mpsc;

use super::Rooms;
use super::link::RoomLink;
use super::room::Outbox;
use super::room::RoomMsg;
use crate::app::AppState;
use crate::error::{AppError, ErrorCode};
use room_wire::{ClientMsg, Refusal, ServerMsg};
use study::rows::SessionRow;

/// The socket's query.
#[derive(Deserialize)]
pub struct SocketQuery {
    /// The session key.
    pub session: String,
}

/// The largest frame a client may send (a move is under 100 bytes).
const MAX_FRAME: usize = 4096;

/// Connection ids: unique over the instances on one database too (a
/// relayed connection keeps its id on the runner), so each process starts
/// at a random point.
static CONNECTIONS: AtomicU64 = AtomicU64::new(0);

fn next_connection() -> u64 {
    if CONNECTIONS.load(Ordering::Relaxed) == 0 {
        let _ =
            CONNECTIONS.compare_exchange(0, study::ids::random_u64() >> 12 | 1, Ordering::Relaxed, Ordering::Relaxed);
    }
    CONNECTIONS.fetch_add(1, Ordering::Relaxed)
}

/// A connection that sends nothing for this long is taken for dropped.
const IDLE: std::time::Duration = std::time::Duration::from_secs(10);

/// Upgrade to the room socket after checking the session.
pub async fn room_socket(
    State(state): State<Arc<AppState>>,
    Query(q): Query<SocketQuery>,
    ws: WebSocketUpgrade,
) -> Result<Response, AppError> {
    let Some(rooms) = state.rooms.clone() else {
        return Err(AppError::new(ErrorCode::NotFound, "this study has one participant per game: no rooms"));
    };
    AppError::check_key(&q.session)?;
    let row = state
        .store
        .session(&q.session)
        .await?
        .filter(|r| r.study == state.study.id)
        .ok_or_else(AppError::unknown_session)?;
    if row.finished_ms.is_some() {
        return Err(AppError::new(ErrorCode::Finished, "this session has finished"));
    }
    if let Some(ending) = crate::ending::ended_early(&state, &row) {
        return Err(AppError::new(ErrorCode::SessionEnded, "the session has ended")
            .with(serde_json::json!({ "ending": ending })));
    }
    if crate::sound_check::sound_pending(&state, &row) {
        return Err(AppError::new(ErrorCode::SoundCheckRequired, "the sound check comes before the game"));
    }
    if crate::check::check_pending(&state, &row) {
        return Err(AppError::new(ErrorCode::CheckRequired, "the comprehension check comes before the game"));
    }
    Ok(ws.max_message_size(MAX_FRAME).max_frame_size(MAX_FRAME).on_upgrade(move |s| run(rooms, row, s)))
}

async fn run(rooms: Arc<Rooms>, row: SessionRow, socket: WebSocket) {
    let conn = next_connection();
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::unbounded_channel::<Arc<str>>();
    let writer = tokio::spawn(async move {
        while let Some(t) = rx.recv().await {
            if sink.send(Message::Text(t.as_ref().into())).await.is_err() {
                break;
            }
        }
        let _ = sink.close().await;
    });
    let say = |t: String| {
        let _ = tx.send(t.into());
    };
    // Where does this participant sit?
    let seated = match rooms.ctx.store.room_of(&row.session).await {
        Ok(r) => r,
        Err(_) => {
            say(ServerMsg::refusal(Refusal::StoreUnavailable));
            drop(tx);
            let _ = writer.await;
            return;
        }
    };
    let (room_key, seat) = match seated {
        Some(room) => {
            let seat = room.seats.iter().find(|s| s.session.as_deref() == Some(&row.session)).map_or(0, |s| s.seat);
            (room.room, seat)
        }
        None => match lobby(&rooms, &row, conn, &tx, &mut stream).await {
            Some(at) => at,
            None => {
                drop(tx);
                writer.abort();
                return;
            }
        },
    };
    let link = match rooms.task(&room_key).await {
        Ok(Some(runner)) => RoomLink::open(runner, rooms.relay(), &room_key, seat, conn, tx.clone()),
        Ok(None) => None,
        Err(_) => {
            say(ServerMsg::refusal(Refusal::StoreUnavailable));
            drop(tx);
            let _ = writer.await;
            return;
        }
    };
    let Some(link) = link else {
        say(ServerMsg::End { room: room_key.clone(), rounds: 0 }.text());
        drop(tx);
        let _ = writer.await;
        return;
    };
    play(&link, &mut stream, &tx, seat, conn).await;
    let _ = link.send(RoomMsg::Leave { seat, conn });
    drop(tx);
    // What the room sent last (its end) goes out before the socket closes.
    let mut writer = writer;
    if tokio::time::timeout(std::time::Duration::from_secs(1), &mut writer).await.is_err() {
        writer.abort();
    }
}

/// Wait in the lobby until seated: the room key and seat, or `None` if the
/// participant went (closed, or silent for [`IDLE`]; it waits anew when it reconnects).
async fn lobby(
    rooms: &Arc<Rooms>,
    row: &SessionRow,
    conn: u64,
    tx: &Outbox,
    stream: &mut SplitStream<WebSocket>,
) -> Option<(String, u32)> {
    let say = |t: String| {
        let _ = tx.send(t.into());
    };
    let mut matched = rooms.wait(row, conn, tx.clone());
    let r = Arc::clone(rooms);
    tokio::spawn(async move { r.match_waiting().await });
    loop {
        tokio::select! {
            m = &mut matched => return m.ok(),
            _ = tokio::time::sleep(IDLE) => {
                rooms.left(&row.session, conn);
                return None;
            }
            msg = stream.next() => match msg {
                Some(Ok(Message::Text(t))) => match serde_json::from_str::<ClientMsg>(&t) {
                    Ok(ClientMsg::Ping { t }) => say(ServerMsg::Pong { t }.text()),
                    Ok(_) => say(ServerMsg::refusal(Refusal::NotInRoom)),
                    Err(_) => say(ServerMsg::refusal(Refusal::Malformed)),
                },
                Some(Ok(Message::Binary(_))) => say(ServerMsg::refusal(Refusal::Malformed)),
                Some(Ok(_)) => {}
                Some(Err(_)) | None => {
                    rooms.left(&row.session, conn);
                    return None;
                }
            }
        }
    }
}

/// Pass the seat's messages to its room until the socket closes or goes
/// silent, or the link is gone.
async fn play(link: &RoomLink, stream: &mut SplitStream<WebSocket>, tx: &Outbox, seat: u32, conn: u64) {
    let say = |t: String| {
        let _ = tx.send(t.into());
    };
    // A socket silent this long is taken for dropped (the page pings every
    // few seconds); one whose room's task is gone here, or whose relayed
    // runner let it go, is closed so that the page reconnects.
    loop {
        let msg = tokio::select! {
            m = tokio::time::timeout(IDLE, stream.next()) => match m {
                Ok(Some(m)) => m,
                _ => break,
            },
            _ = link.closed() => break,
        };
        let text = match msg {
            Ok(Message::Text(t)) => t,
            Ok(Message::Binary(_)) => {
                say(ServerMsg::refusal(Refusal::Malformed));
                continue;
            }
            Ok(Message::Close(_)) | Err(_) => break,
            Ok(_) => continue,
        };
        let m = match serde_json::from_str::<ClientMsg>(&text) {
            Ok(m) => m,
            Err(_) => {
                say(ServerMsg::refusal(Refusal::Malformed));
                continue;
            }
        };
        let sent = match m {
            ClientMsg::Ping { t } => {
                say(ServerMsg::Pong { t }.text());
                Ok(())
            }
            ClientMsg::Ready => link.send(RoomMsg::Ready { seat }),
            ClientMsg::Move { round, input, seat: claimed } => {
                link.send(RoomMsg::Move { seat, conn, round, input, claimed })
            }
        };
        if sent.is_err() {
            say(ServerMsg::refusal(Refusal::RoomEnded));
        }
    }
}
