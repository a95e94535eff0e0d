//! The messages both ways, their refusal codes and the inputs' names.

use kitchen::crowd::{Controller, CrowdRecord, CrowdView};
use layout::{Dir, HumanInput};
use serde::{Deserialize, Serialize};

/// A message from the client.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ClientMsg {
    /// The participant has read the legend and is ready to play.
    Ready,
    /// A move for round `round` (the number of rounds resolved so far).
    Move {
        /// The round it is for.
        round: u32,
        /// `up`, `down`, `left`, `right` or `wait`.
        input: String,
        /// The seat it is for (optional; checked when given).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        seat: Option<u32>,
    },
    /// Keep-alive; answered with `pong` carrying `t` back.
    Ping {
        /// The client's clock, echoed.
        #[serde(default)]
        t: f64,
    },
}

impl ClientMsg {
    /// A move for `round`, or `None` for the automatic withdrawal (never sent).
    pub fn moving(round: u32, input: HumanInput) -> Option<ClientMsg> {
        let name = input_name(input);
        (input != HumanInput::None).then(|| ClientMsg::Move { round, input: name.to_string(), seat: None })
    }

    /// As a text frame.
    pub fn text(&self) -> String {
        serde_json::to_string(self).expect("messages serialise")
    }

    /// A text frame as a message (an unknown type or field is an error).
    pub fn parse(text: &str) -> Result<ClientMsg, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }
}

/// Why a message was refused (`code` on the socket; stable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refusal {
    /// Not JSON, or not a message this server knows.
    Malformed,
    /// A move for a round other than the current one.
    StaleRound,
    /// A move for another participant's seat.
    WrongSeat,
    /// The room has ended.
    RoomEnded,
    /// The room's clock has not started.
    NotStarted,
    /// Not in a room yet (still in the lobby).
    NotInRoom,
    /// This seat has a move for this round already.
    AlreadyMoved,
    /// The move does nothing here (into a wall or a counter).
    MoveDoesNothing,
    /// The seat is reaching in: its next step is the automatic withdrawal.
    Withdrawing,
    /// The session is unknown, finished, or not in this study.
    UnknownSession,
    /// The study stores nothing now (the database is away); try again.
    StoreUnavailable,
}

impl Refusal {
    /// Every refusal, in the order of their codes' documentation.
    pub const ALL: [Refusal; 11] = [
        Refusal::Malformed,
        Refusal::StaleRound,
        Refusal::WrongSeat,
        Refusal::RoomEnded,
        Refusal::NotStarted,
        Refusal::NotInRoom,
        Refusal::AlreadyMoved,
        Refusal::MoveDoesNothing,
        Refusal::Withdrawing,
        Refusal::UnknownSession,
        Refusal::StoreUnavailable,
    ];

    /// The stable code (`stale_round`, ...).
    pub fn code(self) -> &'static str {
        match self {
            Refusal::Malformed => "malformed",
            Refusal::StaleRound => "stale_round",
            Refusal::WrongSeat => "wrong_seat",
            Refusal::RoomEnded => "room_ended",
            Refusal::NotStarted => "not_started",
            Refusal::NotInRoom => "not_in_room",
            Refusal::AlreadyMoved => "already_moved",
            Refusal::MoveDoesNothing => "move_does_nothing",
            Refusal::Withdrawing => "withdrawing",
            Refusal::UnknownSession => "unknown_session",
            Refusal::StoreUnavailable => "store_unavailable",
        }
    }

    /// The human-readable reason.
    pub fn message(self) -> &'static str {
        match self {
            Refusal::Malformed => "the message is not one this server knows",
            Refusal::StaleRound => "the move is for another round than the current one",
            Refusal::WrongSeat => "the move is for another seat than this participant's",
            Refusal::RoomEnded => "the room has ended",
            Refusal::NotStarted => "the room's clock has not started",
            Refusal::NotInRoom => "not in a room yet",
            Refusal::AlreadyMoved => "this seat has a move for this round already",
            Refusal::MoveDoesNothing => "the move does nothing here",
            Refusal::Withdrawing => "the seat withdraws by itself this round",
            Refusal::UnknownSession => "unknown or finished session",
            Refusal::StoreUnavailable => "the study's database is not reachable; try again",
        }
    }
}

/// One seat as the clients see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeatState {
    /// Who plays it now.
    pub controller: Controller,
    /// Its participant has a connection.
    pub connected: bool,
    /// Simulated from the start.
    pub simulated: bool,
    /// It has a move for the coming round (the marker).
    pub pending: bool,
}

/// A message from the server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ServerMsg {
    /// Waiting for partners.
    Lobby {
        /// Participants waiting (this one included).
        waiting: u32,
        /// How long this one has waited (ms).
        waited_ms: u64,
        /// After this long, a simulated partner (ms).
        timeout_ms: u64,
    },
    /// A room was formed.
    Matched {
        /// Room key.
        room: String,
        /// This participant's seat (0-based).
        seat: u32,
        /// The room's condition.
        condition: String,
        /// Seats.
        humans: u32,
        /// Per seat: simulated from the start.
        simulated: Vec<bool>,
        /// Where the room's tables are (`tables/<key>.json`: its scenario
        /// version's); absent from a server before scenario versions.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tables: Option<String>,
    },
    /// The whole state (on every join, and when the clock starts).
    State {
        /// Room key.
        room: String,
        /// This participant's seat.
        seat: u32,
        /// The room's condition.
        condition: String,
        /// Rounds resolved so far (the next move is for this round).
        round: u32,
        /// The clock runs.
        started: bool,
        /// Time left (ms); the full duration before the start.
        remaining_ms: u64,
        /// What every seat sees before the coming round.
        view: CrowdView,
        /// Per seat.
        seats: Vec<SeatState>,
        /// The last resolved round, if any (for the animation).
        last: Option<Box<CrowdRecord>>,
    },
    /// A resolved, committed round.
    Round {
        /// The round's record (every seat's move, advice per human, state hash).
        record: Box<CrowdRecord>,
        /// The view before the next round.
        view: CrowdView,
        /// Time left (ms).
        remaining_ms: u64,
        /// Per seat.
        seats: Vec<SeatState>,
    },
    /// A seat has chosen its move for the coming round.
    Pending {
        /// The seat.
        seat: u32,
        /// The round.
        round: u32,
        /// The move (`up`, ..., `wait`), for the partner's marker.
        input: String,
    },
    /// A seat's controller or connection changed.
    Seats {
        /// Per seat.
        seats: Vec<SeatState>,
    },
    /// The room has ended: on to the questionnaire.
    End {
        /// Room key.
        room: String,
        /// Rounds played.
        rounds: u32,
    },
    /// A refused message.
    Error {
        /// Stable code.
        code: Refusal,
        /// Why.
        message: String,
    },
    /// The answer to a ping.
    Pong {
        /// The client's clock, echoed.
        t: f64,
    },
}

impl ServerMsg {
    /// As a text frame.
    pub fn text(&self) -> String {
        serde_json::to_string(self).expect("messages serialise")
    }

    /// A refusal as a text frame.
    pub fn refusal(code: Refusal) -> String {
        ServerMsg::Error { code, message: code.message().to_string() }.text()
    }
}

/// A move's name as an input.
pub fn parse_input(s: &str) -> Option<HumanInput> {
    Some(match s {
        "up" => HumanInput::Key(Dir::Up),
        "down" => HumanInput::Key(Dir::Down),
        "left" => HumanInput::Key(Dir::Left),
        "right" => HumanInput::Key(Dir::Right),
        "wait" => HumanInput::Wait,
        _ => return None,
    })
}

/// An input's name (`none` for the automatic withdrawal).
pub fn input_name(i: HumanInput) -> &'static str {
    match i {
        HumanInput::Key(Dir::Up) => "up",
        HumanInput::Key(Dir::Down) => "down",
        HumanInput::Key(Dir::Left) => "left",
        HumanInput::Key(Dir::Right) => "right",
        HumanInput::Wait => "wait",
        HumanInput::None => "none",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_messages_parse_and_unknown_ones_do_not() {
        let m: ClientMsg = serde_json::from_str(r#"{"type":"move","round":3,"input":"up"}"#).unwrap();
        assert_eq!(m, ClientMsg::Move { round: 3, input: "up".into(), seat: None });
        assert!(serde_json::from_str::<ClientMsg>(r#"{"type":"ready"}"#).is_ok());
        for bad in [
            r#"{"type":"jump"}"#,
            r#"{"type":"move","round":-1,"input":"up"}"#,
            "[]",
            "move",
            r#"{"type":"move","round":1,"input":"up","x":1}"#,
        ] {
            assert!(serde_json::from_str::<ClientMsg>(bad).is_err(), "{bad}");
        }
        for name in ["up", "down", "left", "right", "wait"] {
            assert_eq!(input_name(parse_input(name).unwrap()), name);
        }
        assert_eq!(parse_input("none"), None, "the withdrawal is the server's, never sent");
    }

    #[test]
    fn refusals_carry_stable_codes() {
        let t = ServerMsg::refusal(Refusal::StaleRound);
        assert!(t.contains(r#""type":"error""#) && t.contains(r#""code":"stale_round""#), "{t}");
        for r in Refusal::ALL {
            assert_eq!(serde_json::to_value(r).unwrap(), serde_json::Value::from(r.code()), "{r:?}");
            assert_eq!(serde_json::from_value::<Refusal>(r.code().into()).unwrap(), r);
        }
    }

    #[test]
    fn client_messages_round_trip_as_the_server_reads_them() {
        for m in [
            ClientMsg::Ready,
            ClientMsg::Ping { t: 12.5 },
            ClientMsg::Move { round: 9, input: "wait".into(), seat: Some(1) },
            ClientMsg::moving(0, HumanInput::Key(Dir::Left)).unwrap(),
        ] {
            assert_eq!(ClientMsg::parse(&m.text()), Ok(m.clone()), "{}", m.text());
        }
        assert_eq!(ClientMsg::moving(4, HumanInput::None), None);
    }
}
