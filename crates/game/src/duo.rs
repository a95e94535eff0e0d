//! Two players on one screen: player 1 on the arrow keys (Space waits),
//! player 2 on W, A, S, D (E waits). A step happens once both have chosen;
//! a choice shows as a marker until the partner's comes, and a player who is
//! reaching in withdraws by itself. The session is a `kitchen::CrowdSession`,
//! its log a `kitchen::CrowdLog` (`adviser replay` checks it). Pilot mode
//! only; the clock does not pause.

use std::sync::Arc;

use crate::gfx::*;
use kitchen::crowd::{Crowd, CrowdLog, CrowdOptions, CrowdOutcome, CrowdSession, CrowdView};
use layout::{Dir, HumanInput};

/// A session of several players on one screen.
pub struct Duo {
    /// The session.
    pub session: CrowdSession,
    /// Its log so far.
    pub log: CrowdLog,
    /// Each player's choice for the coming step.
    pub pending: Vec<Option<HumanInput>>,
    /// The view before the last step (for the animation).
    pub prev: CrowdView,
    /// The current view.
    pub view: CrowdView,
}

/// Each player's key this frame (player 1: arrows and Space; player 2: W, A, S, D and E).
pub fn keys() -> [Option<HumanInput>; 2] {
    let pick = |keys: [(KeyCode, HumanInput); 5]| keys.into_iter().find(|(k, _)| is_key_pressed(*k)).map(|(_, i)| i);
    [
        pick([
            (KeyCode::Up, HumanInput::Key(Dir::Up)),
            (KeyCode::Down, HumanInput::Key(Dir::Down)),
            (KeyCode::Left, HumanInput::Key(Dir::Left)),
            (KeyCode::Right, HumanInput::Key(Dir::Right)),
            (KeyCode::Space, HumanInput::Wait),
        ]),
        pick([
            (KeyCode::W, HumanInput::Key(Dir::Up)),
            (KeyCode::S, HumanInput::Key(Dir::Down)),
            (KeyCode::A, HumanInput::Key(Dir::Left)),
            (KeyCode::D, HumanInput::Key(Dir::Right)),
            (KeyCode::E, HumanInput::Wait),
        ]),
    ]
}

impl Duo {
    /// A new session and its log (the header written).
    pub fn new(
        crowd: Arc<Crowd>,
        condition: kitchen::Condition,
        seed: u64,
        options: CrowdOptions,
        session_id: &str,
        participant_ids: &[String],
    ) -> Result<Duo, String> {
        if crowd.num_humans() > 2 {
            return Err(format!("one screen takes two players; this kitchen has {} humans", crowd.num_humans()));
        }
        let session = CrowdSession::new(crowd, condition, seed, options).map_err(|e| e.to_string())?;
        let log = CrowdLog::new(&session, seed, session_id, participant_ids);
        let view = session.view();
        Ok(Duo { session, log, pending: vec![None; view.humans.len()], prev: view.clone(), view })
    }

    /// Take this frame's keys; step once every player has chosen. The record, if a step happened.
    pub fn update(&mut self, keys: [Option<HumanInput>; 2], time_ms: f64) -> Option<kitchen::crowd::CrowdRecord> {
        for (h, p) in self.pending.iter_mut().enumerate() {
            if self.view.withdrawing[h] {
                *p = Some(HumanInput::None);
            } else if let Some(k) = keys.get(h).copied().flatten() {
                *p = Some(k);
            }
        }
        if self.pending.iter().any(Option::is_none) {
            return None;
        }
        let inputs: Vec<HumanInput> = self.pending.iter().map(|p| p.expect("all chosen")).collect();
        let before = self.view.clone();
        match self.session.step_at(&inputs, Some(time_ms)) {
            CrowdOutcome::Stepped(r) => {
                self.pending.iter_mut().for_each(|p| *p = None);
                self.view = self.session.view();
                self.prev = if r.reset { self.view.clone() } else { before };
                self.log.steps.push((*r).clone());
                Some(*r)
            }
            CrowdOutcome::Ignored => {
                // A key that does nothing (into a wall): that player chooses again.
                for (h, p) in self.pending.iter_mut().enumerate() {
                    if !self.view.withdrawing[h] {
                        let one = self.session.crowd().kitchen().layout().human_step_of(
                            layout::HumanId(h as u32),
                            self.view.humans[h],
                            inputs[h],
                        );
                        if one.is_none() {
                            *p = None;
                        }
                    }
                }
                None
            }
        }
    }

    /// The view and each player's pending choice, for the page hook.
    pub fn published(&self) -> String {
        let mut v = serde_json::to_value(&self.view).expect("view serialises");
        v["pending"] = serde_json::json!(self.pending.iter().map(Option::is_some).collect::<Vec<_>>());
        v.to_string()
    }
}
