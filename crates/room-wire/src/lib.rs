//! What a room's WebSocket carries: JSON text frames, one message each.
//! The client sends `ready` and `move`; the server sends the lobby's
//! status, the match, the full state (on every join), each committed round,
//! partners' pending moves, seat changes, the end, and refusals with a
//! stable `code`.
//!
//! Every message is an owned type that serialises and deserialises, so the
//! study server, the browser game (this crate builds for wasm32) and the
//! load generator speak through one definition.
//!
//! ```
//! use layout::{Dir, HumanInput};
//! use room_wire::{ClientMsg, Refusal, ServerMsg};
//!
//! // The game's move, as the server reads it.
//! let text = ClientMsg::moving(3, HumanInput::Key(Dir::Up)).unwrap().text();
//! assert_eq!(text, r#"{"type":"move","round":3,"input":"up"}"#);
//! assert_eq!(ClientMsg::parse(&text), Ok(ClientMsg::Move { round: 3, input: "up".into(), seat: None }));
//!
//! // A refusal, as a client reads it.
//! let refusal = ServerMsg::refusal(Refusal::StaleRound);
//! match ServerMsg::parse(&refusal).unwrap() {
//!     ServerMsg::Error { code, .. } => assert_eq!(code, Refusal::StaleRound),
//!     other => panic!("{other:?}"),
//! }
//! ```

mod messages;
mod parse;
mod seat;

pub use messages::{ClientMsg, Refusal, SeatState, ServerMsg, input_name, parse_input};
pub use seat::{RoundHead, SeatMsg};
