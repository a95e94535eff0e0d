//! What a seat reads of the server's messages ([`SeatMsg`]): the browser
//! game's reading, which keeps only what a seat draws and acts on. A
//! round's record comes as its head ([`RoundHead`]: its index and whether
//! everyone was reset), since the server keeps the room's log and the seat
//! draws the view; reading the whole record was the largest part of the
//! reading in the seat's wasm. The projection of the full reading
//! ([`SeatMsg::of`]) is its oracle in the tests.

use kitchen::crowd::CrowdView;
use serde::Deserialize;

use crate::messages::{Refusal, SeatState, ServerMsg};
use crate::parse::{Seats, Tag, of};

/// The part of a round's record a seat uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub struct RoundHead {
    /// The round's index, from 0.
    pub index: u32,
    /// The round reset everyone (a violation or a collision: the fade).
    pub reset: bool,
}

/// A server message as a seat reads it.
#[derive(Clone, Debug, PartialEq)]
pub enum SeatMsg {
    /// The whole state (on every join, and when the clock starts).
    State {
        /// Rounds resolved so far.
        round: u32,
        /// The clock runs.
        started: bool,
        /// Time left (ms).
        remaining_ms: u64,
        /// The view after the last round.
        view: CrowdView,
        /// Every seat.
        seats: Vec<SeatState>,
    },
    /// A committed round.
    Round {
        /// Its record's head.
        head: RoundHead,
        /// The view after it.
        view: CrowdView,
        /// Time left (ms).
        remaining_ms: u64,
        /// Every seat.
        seats: Vec<SeatState>,
    },
    /// A seat has a move for `round`.
    Pending {
        /// The seat.
        seat: u32,
        /// The round the move is for.
        round: u32,
    },
    /// The seats changed (a participant left or came back).
    Seats {
        /// Every seat.
        seats: Vec<SeatState>,
    },
    /// The room has ended.
    End,
    /// A refusal.
    Error {
        /// Its stable code.
        code: Refusal,
    },
    /// The lobby's status, the match or a pong: the page's, not the seat's.
    Page,
}

#[derive(Deserialize)]
struct State {
    round: u32,
    started: bool,
    remaining_ms: u64,
    view: CrowdView,
    seats: Vec<SeatState>,
}

#[derive(Deserialize)]
struct Round {
    record: RoundHead,
    view: CrowdView,
    remaining_ms: u64,
    seats: Vec<SeatState>,
}

#[derive(Deserialize)]
struct Pending {
    seat: u32,
    round: u32,
}

#[derive(Deserialize)]
struct Error {
    code: Refusal,
}

impl SeatMsg {
    /// A text frame as a seat reads it (by its `type`, then as that
    /// variant's fields the seat uses; other fields are not read).
    pub fn parse(text: &str) -> Result<SeatMsg, String> {
        let tag: Tag<'_> = of(text)?;
        Ok(match &*tag.kind {
            "state" => {
                let m: State = of(text)?;
                SeatMsg::State {
                    round: m.round,
                    started: m.started,
                    remaining_ms: m.remaining_ms,
                    view: m.view,
                    seats: m.seats,
                }
            }
            "round" => {
                let m: Round = of(text)?;
                SeatMsg::Round { head: m.record, view: m.view, remaining_ms: m.remaining_ms, seats: m.seats }
            }
            "pending" => {
                let m: Pending = of(text)?;
                SeatMsg::Pending { seat: m.seat, round: m.round }
            }
            "seats" => SeatMsg::Seats { seats: of::<Seats>(text)?.seats },
            "end" => SeatMsg::End,
            "error" => SeatMsg::Error { code: of::<Error>(text)?.code },
            "lobby" | "matched" | "pong" => SeatMsg::Page,
            other => return Err(format!("unknown message type `{other}`")),
        })
    }

    /// What a seat keeps of a message read whole.
    pub fn of(m: &ServerMsg) -> SeatMsg {
        match m {
            ServerMsg::State { round, started, remaining_ms, view, seats, .. } => SeatMsg::State {
                round: *round,
                started: *started,
                remaining_ms: *remaining_ms,
                view: view.clone(),
                seats: seats.clone(),
            },
            ServerMsg::Round { record, view, remaining_ms, seats } => SeatMsg::Round {
                head: RoundHead { index: record.index, reset: record.reset },
                view: view.clone(),
                remaining_ms: *remaining_ms,
                seats: seats.clone(),
            },
            ServerMsg::Pending { seat, round, .. } => SeatMsg::Pending { seat: *seat, round: *round },
            ServerMsg::Seats { seats } => SeatMsg::Seats { seats: seats.clone() },
            ServerMsg::End { .. } => SeatMsg::End,
            ServerMsg::Error { code, .. } => SeatMsg::Error { code: *code },
            ServerMsg::Lobby { .. } | ServerMsg::Matched { .. } | ServerMsg::Pong { .. } => SeatMsg::Page,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::tests::every_message;

    /// The oracle: the full reading, then what a seat keeps of it.
    #[test]
    fn a_seat_reads_every_message_as_the_projection_of_the_full_reading() {
        for m in every_message() {
            let text = m.text();
            assert_eq!(SeatMsg::parse(&text), Ok(SeatMsg::of(&m)), "{text}");
            // A field neither reader knows is ignored by both.
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            v["later"] = 1.into();
            let t = v.to_string();
            assert_eq!(SeatMsg::parse(&t), Ok(SeatMsg::of(&ServerMsg::parse(&t).unwrap())), "{t}");
        }
    }

    /// Every frame a seat refuses, the full reading refuses too; a record
    /// the seat reads only by its head is the one leniency, and a record
    /// without its head is still refused.
    #[test]
    fn what_a_seat_refuses_the_full_reading_refuses() {
        for bad in [
            "not json",
            "[]",
            r#"{"waiting":1}"#,
            r#"{"type":"jump"}"#,
            r#"{"type":7}"#,
            r#"{"type":"pending","seat":0}"#,
            r#"{"type":"pending","seat":-1,"round":3,"input":"up"}"#,
            r#"{"type":"error","code":"no_such_code","message":"x"}"#,
            r#"{"type":"seats","seats":[{"controller":"nobody"}]}"#,
            r#"{"type":"round","record":{"index":1},"view":null,"remaining_ms":0,"seats":[]}"#,
        ] {
            assert!(SeatMsg::parse(bad).is_err(), "{bad}");
            assert!(ServerMsg::parse(bad).is_err(), "{bad}");
        }
        let round = every_message().into_iter().find(|m| matches!(m, ServerMsg::Round { .. })).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&round.text()).unwrap();
        v["record"].as_object_mut().unwrap().remove("reset");
        assert!(SeatMsg::parse(&v.to_string()).is_err(), "a record without its head");
        v["record"] = serde_json::json!({"index": 4, "reset": true});
        let t = v.to_string();
        assert!(ServerMsg::parse(&t).is_err(), "the full reading needs the whole record");
        assert!(matches!(SeatMsg::parse(&t), Ok(SeatMsg::Round { head: RoundHead { index: 4, reset: true }, .. })));
    }
}
