//! [`ServerMsg::parse`] without serde's buffering of internally tagged
//! enums: the `type` is read first, then the message is read again as its
//! variant's own struct, straight from the text. serde's derive for
//! `#[serde(tag = "type")]` buffers every message into its `Content` and
//! deserializes each variant from that buffer, a second copy of every
//! nested type's deserializer (the view, the record); in the browser game
//! that copy was a tenth of the wasm. The derived `Deserialize` of
//! [`ServerMsg`] stays, for other readers, and is this parser's oracle in
//! the tests: both give the same message for every variant.

use serde::Deserialize;

use kitchen::crowd::{CrowdRecord, CrowdView};

use crate::messages::{Refusal, SeatState, ServerMsg};

/// A message's `type` (shared with the seat's reading).
#[derive(Deserialize)]
pub(crate) struct Tag<'a> {
    #[serde(rename = "type", borrow)]
    pub(crate) kind: std::borrow::Cow<'a, str>,
}

#[derive(Deserialize)]
struct Lobby {
    waiting: u32,
    waited_ms: u64,
    timeout_ms: u64,
}

#[derive(Deserialize)]
struct Matched {
    room: String,
    seat: u32,
    condition: String,
    humans: u32,
    simulated: Vec<bool>,
    #[serde(default)]
    tables: Option<String>,
}

#[derive(Deserialize)]
struct State {
    room: String,
    seat: u32,
    condition: String,
    round: u32,
    started: bool,
    remaining_ms: u64,
    view: CrowdView,
    seats: Vec<SeatState>,
    last: Option<Box<CrowdRecord>>,
}

#[derive(Deserialize)]
struct Round {
    record: Box<CrowdRecord>,
    view: CrowdView,
    remaining_ms: u64,
    seats: Vec<SeatState>,
}

#[derive(Deserialize)]
struct Pending {
    seat: u32,
    round: u32,
    input: String,
}

#[derive(Deserialize)]
pub(crate) struct Seats {
    pub(crate) seats: Vec<SeatState>,
}

#[derive(Deserialize)]
struct End {
    room: String,
    rounds: u32,
}

#[derive(Deserialize)]
struct Error {
    code: Refusal,
    message: String,
}

#[derive(Deserialize)]
struct Pong {
    t: f64,
}

/// `text` read as `T`, its error as text.
pub(crate) fn of<'a, T: Deserialize<'a>>(text: &'a str) -> Result<T, String> {
    serde_json::from_str(text).map_err(|e| e.to_string())
}

impl ServerMsg {
    /// A text frame as a message (read by its `type`, then as that
    /// variant, without serde's buffering: see this module's note).
    pub fn parse(text: &str) -> Result<ServerMsg, String> {
        server_msg(text)
    }
}

fn server_msg(text: &str) -> Result<ServerMsg, String> {
    let tag: Tag<'_> = of(text)?;
    Ok(match &*tag.kind {
        "lobby" => {
            let m: Lobby = of(text)?;
            ServerMsg::Lobby { waiting: m.waiting, waited_ms: m.waited_ms, timeout_ms: m.timeout_ms }
        }
        "matched" => {
            let m: Matched = of(text)?;
            ServerMsg::Matched {
                room: m.room,
                seat: m.seat,
                condition: m.condition,
                humans: m.humans,
                simulated: m.simulated,
                tables: m.tables,
            }
        }
        "state" => {
            let m: State = of(text)?;
            ServerMsg::State {
                room: m.room,
                seat: m.seat,
                condition: m.condition,
                round: m.round,
                started: m.started,
                remaining_ms: m.remaining_ms,
                view: m.view,
                seats: m.seats,
                last: m.last,
            }
        }
        "round" => {
            let m: Round = of(text)?;
            ServerMsg::Round { record: m.record, view: m.view, remaining_ms: m.remaining_ms, seats: m.seats }
        }
        "pending" => {
            let m: Pending = of(text)?;
            ServerMsg::Pending { seat: m.seat, round: m.round, input: m.input }
        }
        "seats" => ServerMsg::Seats { seats: of::<Seats>(text)?.seats },
        "end" => {
            let m: End = of(text)?;
            ServerMsg::End { room: m.room, rounds: m.rounds }
        }
        "error" => {
            let m: Error = of(text)?;
            ServerMsg::Error { code: m.code, message: m.message }
        }
        "pong" => ServerMsg::Pong { t: of::<Pong>(text)?.t },
        other => return Err(format!("unknown message type `{other}`")),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use kitchen::crowd::Controller;
    use layout::{Dir, HumanInput};

    /// A real view and record: the duo kitchen's, after a few rounds.
    fn view_and_record() -> (CrowdView, CrowdRecord) {
        let scenario = layout::parse_scenario(include_str!("../../../assets/scenarios/burger-duo.toml")).unwrap();
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
        let crowd = kitchen::Crowd::new(std::sync::Arc::new(kitchen::Kitchen::with_humans(tables).unwrap())).unwrap();
        let mut session = kitchen::CrowdSession::new(
            std::sync::Arc::new(crowd),
            kitchen::Condition::LeastLimiting,
            7,
            kitchen::CrowdOptions::default(),
        )
        .unwrap();
        let mut last = None;
        for k in 0..6 {
            let keys = [HumanInput::Key([Dir::Down, Dir::Left, Dir::Right][k % 3]), HumanInput::Wait];
            if let kitchen::crowd::CrowdOutcome::Stepped(r) = session.step(&keys) {
                last = Some(*r);
            }
        }
        (session.view(), last.expect("a round was played"))
    }

    /// The oracle: serde's derived reading of the same text.
    fn derived(text: &str) -> Result<ServerMsg, String> {
        serde_json::from_str::<ServerMsg>(text).map_err(|e| e.to_string())
    }

    /// One of every message, with a real view and record (both kinds of
    /// `state` and `matched`).
    pub(crate) fn every_message() -> Vec<ServerMsg> {
        let (view, record) = view_and_record();
        let seats = vec![
            SeatState { controller: Controller::Human, connected: true, simulated: false, pending: true },
            SeatState { controller: Controller::Bot, connected: false, simulated: true, pending: false },
        ];
        [
            ServerMsg::Lobby { waiting: 2, waited_ms: 1500, timeout_ms: 180_000 },
            ServerMsg::Matched {
                room: "r\"1".into(),
                seat: 1,
                condition: "least-limiting".into(),
                humans: 2,
                simulated: vec![false, true],
                tables: Some("tables/00ff.json".into()),
            },
            ServerMsg::Matched {
                room: "r1".into(),
                seat: 0,
                condition: "no-advice".into(),
                humans: 2,
                simulated: vec![false, false],
                tables: None,
            },
            ServerMsg::State {
                room: "r1".into(),
                seat: 1,
                condition: "least-limiting".into(),
                round: 6,
                started: true,
                remaining_ms: 90_000,
                view: view.clone(),
                seats: seats.clone(),
                last: Some(Box::new(record.clone())),
            },
            ServerMsg::State {
                room: "r1".into(),
                seat: 0,
                condition: "least-limiting".into(),
                round: 0,
                started: false,
                remaining_ms: 120_000,
                view: view.clone(),
                seats: seats.clone(),
                last: None,
            },
            ServerMsg::Round { record: Box::new(record), view, remaining_ms: 80_500, seats: seats.clone() },
            ServerMsg::Pending { seat: 0, round: 3, input: "up".into() },
            ServerMsg::Seats { seats },
            ServerMsg::End { room: "r1".into(), rounds: 40 },
            ServerMsg::Error { code: Refusal::StaleRound, message: "late".into() },
            ServerMsg::Pong { t: 3.25 },
        ]
        .into()
    }

    #[test]
    fn every_message_reads_as_the_derived_deserializer_reads_it() {
        for m in every_message() {
            let text = m.text();
            assert_eq!(server_msg(&text), Ok(m.clone()), "{text}");
            assert_eq!(server_msg(&text), derived(&text), "{text}");
            // A field the reader does not know is ignored by both; `last` may be left out.
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            v["later"] = 1.into();
            if v["type"] == "state" && v["last"].is_null() {
                v.as_object_mut().unwrap().remove("last");
            }
            let t = v.to_string();
            assert_eq!(server_msg(&t), derived(&t), "{t}");
            assert_eq!(server_msg(&t), Ok(m), "{t}");
        }
    }

    #[test]
    fn bad_frames_are_refused_as_the_derived_deserializer_refuses_them() {
        for bad in [
            "not json",
            "[]",
            r#"{"waiting":1}"#,
            r#"{"type":"jump"}"#,
            r#"{"type":7}"#,
            r#"{"type":"lobby","waiting":-1,"waited_ms":0,"timeout_ms":0}"#,
            r#"{"type":"pending","seat":0,"round":3}"#,
            r#"{"type":"error","code":"no_such_code","message":"x"}"#,
            r#"{"type":"pong","t":"soon"}"#,
        ] {
            assert!(server_msg(bad).is_err() && derived(bad).is_err(), "{bad}");
        }
    }
}
