//! What a step shows and leaves behind: the [`View`] before a step, the
//! [`StepRecord`] logged for it, and [`StepOutcome`].
//!
//! **Invariant:** the field order of [`StepRecord`] is the order of the keys
//! in every stored log line; it never changes (a test pins it).

use layout::{HumanInput, HumanMove, Pose};
use serde::{Deserialize, Serialize};
use tables::RobotStateId;

use crate::advice::{Advice, Arrow};

/// What the participant must see before the coming step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Steps taken so far.
    pub step: u32,
    /// The robot's pose.
    pub robot: Pose,
    /// The robot's move for the coming step (`idle`, `up`, `interact`, ...).
    pub robot_next: String,
    /// The human's pose.
    pub human: Pose,
    /// The human's ingredients, in tray order.
    pub human_inventory: Vec<String>,
    /// The robot's ingredients, in tray order.
    pub robot_inventory: Vec<String>,
    /// Human burgers delivered.
    pub human_burgers: u32,
    /// Robot burgers delivered.
    pub robot_burgers: u32,
    /// Violations so far.
    pub violations: u32,
    /// Advice for the coming step.
    pub advice: Advice,
    /// The NextMove arrow, when the condition shows one.
    pub arrow: Option<Arrow>,
    /// The marker over the human's plate: the human's inventory is complete.
    pub delivery_marker: bool,
    /// A reset just happened: fade to black.
    pub fading: bool,
    /// The robot is delivering (task done).
    pub delivering: bool,
    /// The human is reaching in; the next step is the automatic withdrawal.
    pub withdrawing: bool,
}

/// One step of the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index, from 0.
    pub index: u32,
    /// Milliseconds since the session started, if the front-end recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_ms: Option<f64>,
    /// The input.
    pub input: HumanInput,
    /// The human's move.
    pub human_move: HumanMove,
    /// The robot's action (name).
    pub robot_move: String,
    /// The human's pose after the step (before any reset).
    pub human: Pose,
    /// The robot's state after the step (before any reset).
    pub robot: RobotStateId,
    /// The robot's pose after the step.
    pub robot_pose: Pose,
    /// Human propositions true in this step.
    pub valuation: Vec<String>,
    /// DFA state after the step (on the way to deliver too; the initial state
    /// once delivered).
    pub dfa: Option<u32>,
    /// The advice that was shown for this step.
    pub advice: Advice,
    /// Whether shown advice was followed (`None` if none was shown).
    pub followed: Option<bool>,
    /// Both reached into the same non-help tray.
    pub collision: bool,
    /// A violation per the condition's rule.
    pub violation: bool,
    /// Positions, inventories and the task were reset.
    pub reset: bool,
    /// The human's inventory after the step.
    pub human_inventory: Vec<String>,
    /// The robot's inventory after the step.
    pub robot_inventory: Vec<String>,
    /// Human burgers so far.
    pub human_burgers: u32,
    /// Robot burgers so far.
    pub robot_burgers: u32,
    /// Hash of the full session state after the step.
    pub state_hash: String,
}

/// The fields of [`StepRecord`] in declaration order: the key order of
/// every stored step line (pinned by a test against the serialization).
pub(crate) const STEP_FIELDS: [&str; 20] = [
    "index",
    "time_ms",
    "input",
    "human_move",
    "robot_move",
    "human",
    "robot",
    "robot_pose",
    "valuation",
    "dfa",
    "advice",
    "followed",
    "collision",
    "violation",
    "reset",
    "human_inventory",
    "robot_inventory",
    "human_burgers",
    "robot_burgers",
    "state_hash",
];

/// The result of a step.
#[derive(Clone, Debug, PartialEq)]
pub enum StepOutcome {
    /// The input does nothing (a key into a wall, or no key while not reaching); no step.
    Ignored,
    /// A step was taken.
    Stepped(Box<StepRecord>),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The top-level keys of a JSON object, in the order written.
    struct Keys(Vec<String>);

    impl<'de> Deserialize<'de> for Keys {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Keys, D::Error> {
            struct V;
            impl<'de> serde::de::Visitor<'de> for V {
                type Value = Keys;
                fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str("an object")
                }
                fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Keys, A::Error> {
                    let mut keys = Vec::new();
                    while let Some((k, _)) = map.next_entry::<String, serde::de::IgnoredAny>()? {
                        keys.push(k);
                    }
                    Ok(Keys(keys))
                }
            }
            d.deserialize_map(V)
        }
    }

    /// Stored logs are compared line by line: the record's keys must keep
    /// their order (and `time_ms` its place, when present).
    #[test]
    fn step_record_field_order_is_pinned() {
        let pose = Pose::at(layout::Pos { x: 1, y: 2 });
        let r = StepRecord {
            index: 3,
            time_ms: Some(1500.0),
            input: HumanInput::Wait,
            human_move: HumanMove::Wait,
            robot_move: "idle".into(),
            human: pose,
            robot: RobotStateId(4),
            robot_pose: pose,
            valuation: vec![],
            dfa: Some(0),
            advice: Advice::None,
            followed: None,
            collision: false,
            violation: false,
            reset: false,
            human_inventory: vec![],
            robot_inventory: vec![],
            human_burgers: 0,
            robot_burgers: 0,
            state_hash: "0000000000000000".into(),
        };
        let line = serde_json::to_string(&r).unwrap();
        let Keys(keys) = serde_json::from_str(&line).unwrap();
        assert_eq!(keys, STEP_FIELDS);
    }
}
