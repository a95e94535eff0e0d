//! A seat in a room of the study server: the server runs the room's
//! kitchen and broadcasts every committed round; the game sends this
//! participant's moves and draws what the server sent (the `CrowdView`s
//! and records the kitchen makes), the partner's chosen move as a marker.
//! The page owns the WebSocket (and reconnects it); messages arrive
//! through `window.adviserRoom` and moves leave through it.

use kitchen::crowd::{Controller, CrowdView};
use layout::HumanInput;
use room_wire::{ClientMsg, Refusal, SeatMsg, SeatState};
use serde::Deserialize;

/// Which seat the page's participant has (from `window.adviserStudy.room`).
#[derive(Clone, Debug, Deserialize)]
pub struct RoomSeat {
    /// 0-based.
    pub seat: u32,
    /// Seats in the room.
    pub humans: u32,
}

/// What a message means for the app.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// Nothing to do.
    None,
    /// The clock runs (or runs on, after a reconnect): this much is left.
    Clock(f64),
    /// A round was resolved; `reset`: everyone was reset (fade).
    Round {
        /// A reset happened.
        reset: bool,
        /// Time left (ms).
        remaining_ms: f64,
    },
    /// The room has ended.
    Ended,
}

/// The state of this participant's seat, as the server has said it.
#[derive(Clone, Debug)]
pub struct Remote {
    /// This participant's seat.
    pub seat: usize,
    /// The current view (after the last round).
    pub view: Option<CrowdView>,
    /// The view before the last round (for the animation).
    pub prev: Option<CrowdView>,
    /// Per seat: it has a move for the coming round.
    pub pending: Vec<bool>,
    /// Per seat: the robot's model plays it now.
    pub bot: Vec<bool>,
    /// Per seat: its participant is connected.
    pub connected: Vec<bool>,
    /// The clock runs.
    pub started: bool,
    /// This participant has said it is ready.
    pub ready: bool,
    /// Rounds resolved (the next move is for this round).
    pub round: u32,
    /// The room has ended.
    pub ended: bool,
    /// The last refusal's code, if any.
    pub refused: Option<String>,
}

impl Remote {
    /// A seat before the server has said anything.
    pub fn new(s: &RoomSeat) -> Remote {
        let k = s.humans as usize;
        Remote {
            seat: s.seat as usize,
            view: None,
            prev: None,
            pending: vec![false; k],
            bot: vec![false; k],
            connected: vec![true; k],
            started: false,
            ready: false,
            round: 0,
            ended: false,
            refused: None,
        }
    }

    fn seats(&mut self, seats: &[SeatState]) {
        for (h, s) in seats.iter().enumerate() {
            if h < self.pending.len() {
                self.pending[h] = s.pending;
                self.bot[h] = s.controller == Controller::Bot;
                self.connected[h] = s.connected;
            }
        }
    }

    /// Take one message from the server (read as a seat reads it:
    /// `room_wire::SeatMsg`, a round's record by its head only).
    pub fn take(&mut self, text: &str) -> Event {
        let Ok(m) = SeatMsg::parse(text) else { return Event::None };
        match m {
            SeatMsg::State { round, started, remaining_ms, view, seats } => {
                self.round = round;
                self.seats(&seats);
                self.prev = Some(view.clone());
                self.view = Some(view);
                self.started = started;
                if started { Event::Clock(remaining_ms as f64) } else { Event::None }
            }
            SeatMsg::Round { head, view, remaining_ms, seats } => {
                self.round = head.index + 1;
                self.prev =
                    if head.reset { Some(view.clone()) } else { self.view.take().or_else(|| Some(view.clone())) };
                self.view = Some(view);
                self.seats(&seats);
                self.refused = None;
                Event::Round { reset: head.reset, remaining_ms: remaining_ms as f64 }
            }
            SeatMsg::Pending { seat, round } => {
                if round == self.round
                    && let Some(p) = self.pending.get_mut(seat as usize)
                {
                    *p = true;
                }
                Event::None
            }
            SeatMsg::Seats { seats } => {
                self.seats(&seats);
                Event::None
            }
            SeatMsg::End => {
                self.ended = true;
                Event::Ended
            }
            SeatMsg::Error { code } => {
                // A refused move: this seat may choose again.
                if code != Refusal::AlreadyMoved {
                    self.pending[self.seat] = false;
                }
                self.refused = Some(code.code().to_string());
                Event::None
            }
            // The page handles the lobby, the match and the pongs.
            SeatMsg::Page => Event::None,
        }
    }

    /// The message that moves this seat with `key`, if it may move now
    /// (the clock runs, it has no move for this round, it is not reaching in).
    pub fn move_for(&mut self, key: HumanInput) -> Option<String> {
        let view = self.view.as_ref()?;
        if !self.started || self.ended || self.pending[self.seat] || view.withdrawing[self.seat] {
            return None;
        }
        let msg = ClientMsg::moving(self.round, key)?;
        self.pending[self.seat] = true;
        Some(msg.text())
    }

    /// The view and seat state for the page hook (`window.adviser.view()`).
    pub fn published(&self) -> String {
        let mut v = self.view.as_ref().map_or(serde_json::Value::Null, |v| serde_json::to_value(v).expect("view"));
        if v.is_object() {
            v["pending"] = serde_json::json!(self.pending);
            v["bot"] = serde_json::json!(self.bot);
            v["connected"] = serde_json::json!(self.connected);
            v["seat"] = serde_json::json!(self.seat);
            v["round"] = serde_json::json!(self.round);
            v["started"] = serde_json::json!(self.started);
        }
        v.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use layout::Dir;

    #[test]
    fn a_seat_moves_once_per_round_and_again_after_a_refusal() {
        let mut r = Remote::new(&RoomSeat { seat: 1, humans: 2 });
        assert_eq!(r.move_for(HumanInput::Wait), None, "no state yet");
        // A real view: the duo kitchen's first one.
        let scenario = layout::parse_scenario(include_str!("../../../assets/scenarios/burger-duo.toml")).unwrap();
        let tables = synthesis::synthesize(&scenario, &synthesis::Options::default()).unwrap().tables;
        let crowd = kitchen::Crowd::new(std::sync::Arc::new(kitchen::Kitchen::with_humans(tables).unwrap())).unwrap();
        let mut session = kitchen::CrowdSession::new(
            std::sync::Arc::new(crowd),
            kitchen::Condition::NoAdvice,
            7,
            kitchen::CrowdOptions::default(),
        )
        .unwrap();
        let view = serde_json::to_value(session.view()).unwrap();
        let seats = serde_json::json!([
            {"controller": "human", "connected": true, "simulated": false, "pending": false},
            {"controller": "human", "connected": true, "simulated": false, "pending": false}
        ]);
        let state = serde_json::json!({"type": "state", "room": "r", "seat": 1, "condition": "no-advice", "round": 3,
            "started": true, "remaining_ms": 5000, "view": view, "seats": seats, "last": null});
        assert_eq!(r.take(&state.to_string()), Event::Clock(5000.0));
        assert!(r.view.is_some());
        let m = r.move_for(HumanInput::Key(Dir::Left)).unwrap();
        assert!(m.contains(r#""round":3"#) && m.contains(r#""input":"left""#), "{m}");
        assert_eq!(r.move_for(HumanInput::Wait), None, "one move per round");
        r.take(r#"{"type":"error","code":"move_does_nothing","message":"x"}"#);
        assert!(r.move_for(HumanInput::Wait).is_some(), "after a refusal the seat chooses again");
        r.take(r#"{"type":"pending","seat":0,"round":3,"input":"up"}"#);
        assert_eq!(r.pending, [true, true]);
        // A round as the server sends it: the seat reads its record's head.
        let kitchen::crowd::CrowdOutcome::Stepped(record) = session.step(&[HumanInput::Wait, HumanInput::Wait]) else {
            panic!("two waits step")
        };
        let seats: Vec<room_wire::SeatState> = serde_json::from_value(seats).unwrap();
        let round = room_wire::ServerMsg::Round { record, view: session.view(), remaining_ms: 4000, seats };
        assert_eq!(r.take(&round.text()), Event::Round { reset: false, remaining_ms: 4000.0 });
        assert_eq!((r.round, r.pending.as_slice()), (1, [false, false].as_slice()), "the next round's moves are open");
        assert_eq!(r.view.as_ref().map(|v| v.step), Some(1));
        assert_eq!(r.take(r#"{"type":"end","room":"r","rounds":3}"#), Event::Ended);
        assert_eq!(r.take("not json"), Event::None);
    }
}
