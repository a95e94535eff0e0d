//! A room client over WebSocket (tokio-tungstenite): what the load
//! generator and the tests use to play a seat as a browser would. It sends
//! the protocol's own messages ([`room_wire::ClientMsg`]).

use std::net::SocketAddr;
use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use room_wire::ClientMsg;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio::net::TcpStream>;

/// Why the client failed.
#[derive(Debug, thiserror::Error)]
pub enum RoomClientError {
    /// Connecting or talking failed.
    #[error("websocket: {0}")]
    Ws(#[from] tokio_tungstenite::tungstenite::Error),
    /// TCP failed.
    #[error("connect: {0}")]
    Io(#[from] std::io::Error),
    /// Nothing came in time.
    #[error("no `{0}` message within the time allowed")]
    Timeout(String),
    /// The server closed the socket.
    #[error("the server closed the socket")]
    Closed,
}

/// One participant's socket.
pub struct RoomClient {
    ws: Socket,
}

impl RoomClient {
    /// Connect for `session` (the server upgrades only a known, unfinished session).
    pub async fn connect(addr: SocketAddr, session: &str) -> Result<RoomClient, RoomClientError> {
        let tcp = tokio::net::TcpStream::connect(addr).await?;
        tcp.set_nodelay(true)?;
        let url = format!("ws://{addr}/api/room/socket?session={session}");
        let (ws, _) = tokio_tungstenite::client_async(url, tcp).await?;
        Ok(RoomClient { ws })
    }

    /// Send a message.
    pub async fn send(&mut self, m: &ClientMsg) -> Result<(), RoomClientError> {
        self.ws.send(Message::text(m.text())).await?;
        Ok(())
    }

    /// Send raw text (tests of malformed frames).
    pub async fn send_text(&mut self, t: &str) -> Result<(), RoomClientError> {
        self.ws.send(Message::text(t.to_string())).await?;
        Ok(())
    }

    /// Send a move for `round`.
    pub async fn send_move(&mut self, round: u32, input: &str) -> Result<(), RoomClientError> {
        self.send(&ClientMsg::Move { round, input: input.to_string(), seat: None }).await
    }

    /// Say the participant is ready.
    pub async fn ready(&mut self) -> Result<(), RoomClientError> {
        self.send(&ClientMsg::Ready).await
    }

    /// The next message, within `wait`.
    pub async fn next(&mut self, wait: Duration) -> Result<Value, RoomClientError> {
        loop {
            let m =
                tokio::time::timeout(wait, self.ws.next()).await.map_err(|_| RoomClientError::Timeout("any".into()))?;
            match m {
                Some(Ok(Message::Text(t))) => {
                    return Ok(serde_json::from_str(&t).unwrap_or(Value::Null));
                }
                Some(Ok(Message::Close(_))) | None => return Err(RoomClientError::Closed),
                Some(Ok(_)) => continue,
                Some(Err(e)) => return Err(e.into()),
            }
        }
    }

    /// The next message of type `ty` (others are skipped), within `wait` in all.
    pub async fn next_of(&mut self, ty: &str, wait: Duration) -> Result<Value, RoomClientError> {
        let end = tokio::time::Instant::now() + wait;
        loop {
            let left = end.saturating_duration_since(tokio::time::Instant::now());
            let v = self.next(left).await.map_err(|e| match e {
                RoomClientError::Timeout(_) => RoomClientError::Timeout(ty.into()),
                e => e,
            })?;
            if v["type"] == ty {
                return Ok(v);
            }
        }
    }

    /// The sending half and a task that forwards every text frame (as
    /// JSON, with its arrival time) to `tx` tagged with `tag`.
    pub fn split(
        self,
        tag: usize,
        tx: tokio::sync::mpsc::UnboundedSender<(usize, Value, std::time::Instant)>,
    ) -> RoomSender {
        let (sink, mut stream) = self.ws.split();
        tokio::spawn(async move {
            while let Some(Ok(m)) = stream.next().await {
                if let Message::Text(t) = m {
                    let v = serde_json::from_str(&t).unwrap_or(Value::Null);
                    if tx.send((tag, v, std::time::Instant::now())).is_err() {
                        break;
                    }
                }
            }
            let _ = tx.send((tag, json!({ "type": "closed" }), std::time::Instant::now()));
        });
        RoomSender { sink }
    }

    /// Close the socket.
    pub async fn close(mut self) {
        let _ = self.ws.close(None).await;
    }
}

/// A simple participant's choice: a move from a fixed cycle that the
/// server may refuse as doing nothing (then `wait` is sent instead).
pub fn cycle_move(round: u32, seat: u32) -> &'static str {
    const MOVES: [&str; 6] = ["up", "left", "down", "right", "up", "wait"];
    MOVES[((round as usize * 7) + seat as usize * 3) % MOVES.len()]
}

/// The sending half of a split [`RoomClient`].
pub struct RoomSender {
    sink: futures_util::stream::SplitSink<Socket, Message>,
}

impl RoomSender {
    /// Send a message.
    pub async fn send(&mut self, m: &ClientMsg) -> Result<(), RoomClientError> {
        self.sink.send(Message::text(m.text())).await?;
        Ok(())
    }

    /// Send a move for `round`.
    pub async fn send_move(&mut self, round: u32, input: &str) -> Result<(), RoomClientError> {
        self.send(&ClientMsg::Move { round, input: input.to_string(), seat: None }).await
    }

    /// Close the socket.
    pub async fn close(mut self) {
        let _ = self.sink.close().await;
    }
}
