//! What a session with several humans keeps and shows: its full state
//! (with the hash every record carries), the record of one step, who
//! played each seat of a room's round, and the players' view.

use layout::{Dir, HumanInput, HumanMove, Inventory, Pose, Target};
use serde::{Deserialize, Serialize};
use tables::{RobotStateId, fnv1a64};

use crate::advice::Advice;
use crate::state::Phase;

/// One human's running totals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct HumanCounters {
    /// Violations (per the condition's rule).
    pub violations: u32,
    /// Collisions with the robot.
    pub collisions: u32,
    /// Burgers delivered.
    pub burgers: u32,
    /// Steps in which advice was shown to this human.
    pub advice_shown: u32,
    /// Steps in which that advice was followed.
    pub advice_followed: u32,
    /// Moves another human blocked.
    pub blocked: u32,
}

/// Everything the next step of a session with several humans depends on.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CrowdState {
    /// Robot decision state.
    pub robot: RobotStateId,
    /// Task or delivery.
    pub phase: Phase,
    /// Where each human is.
    pub humans: Vec<Pose>,
    /// Each human's ingredients.
    pub inventories: Vec<Inventory>,
    /// The robot's ingredients.
    pub robot_inventory: Inventory,
    /// The random generator's state (robot action outcomes).
    pub rng: u64,
    /// A reset happened in the last step.
    pub fading: bool,
    /// Steps taken.
    pub steps: u32,
    /// Robot burgers delivered.
    pub robot_burgers: u32,
    /// Per human totals.
    pub counters: Vec<HumanCounters>,
    /// Resets (any human's violation).
    pub resets: u32,
}

impl CrowdState {
    /// A 64-bit FNV-1a hash over a fixed little-endian encoding of every field.
    pub fn hash(&self) -> String {
        let (phase, q) = match self.phase {
            Phase::Task(q) => (0u64, q),
            Phase::Delivering(q) => (1, q),
        };
        let mut words: Vec<u64> = vec![self.robot.0 as u64, phase, q as u64, self.humans.len() as u64];
        for (i, p) in self.humans.iter().enumerate() {
            let reach = match p.reach {
                None => 0u64,
                Some(Target::Plate) => 1,
                Some(Target::Tray(t)) => 2 + t.0 as u64,
            };
            let c = &self.counters[i];
            words.extend([
                p.pos.x as u64 | (p.pos.y as u64) << 8 | reach << 16,
                self.inventories[i].0 as u64,
                c.violations as u64,
                c.collisions as u64,
                c.burgers as u64,
                c.advice_shown as u64,
                c.advice_followed as u64,
                c.blocked as u64,
            ]);
        }
        words.extend([
            self.robot_inventory.0 as u64,
            self.rng,
            self.fading as u64,
            self.steps as u64,
            self.robot_burgers as u64,
            self.resets as u64,
        ]);
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        format!("{:016x}", fnv1a64(&bytes))
    }
}

/// One step of a log with several humans.
///
/// **Invariant:** the field order is the key order of every stored line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdRecord {
    /// Step index, from 0.
    pub index: u32,
    /// Milliseconds since the session started, if the front-end recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_ms: Option<f64>,
    /// Each human's input.
    pub inputs: Vec<HumanInput>,
    /// Each human's move.
    pub human_moves: Vec<HumanMove>,
    /// Each human's move another human blocked, if any.
    pub blocked: Vec<Option<Dir>>,
    /// The robot's action (name).
    pub robot_move: String,
    /// Each human's pose after the step (before any reset).
    pub humans: Vec<Pose>,
    /// The robot's state after the step.
    pub robot: RobotStateId,
    /// The robot's pose after the step.
    pub robot_pose: Pose,
    /// Human propositions true in this step, every human's.
    pub valuation: Vec<String>,
    /// DFA state after the step.
    pub dfa: Option<u32>,
    /// The split order the advice came from, where the orders differ.
    pub order: Option<u32>,
    /// The advice each human was shown for this step.
    pub advice: Vec<Advice>,
    /// Per human: whether its advice was followed (`None` without advice).
    pub followed: Vec<Option<bool>>,
    /// Per human: it collided with the robot.
    pub collisions: Vec<bool>,
    /// Per human: a violation per the condition's rule.
    pub violations: Vec<bool>,
    /// Positions, inventories and the task were reset.
    pub reset: bool,
    /// Each human's inventory after the step.
    pub human_inventories: Vec<Vec<String>>,
    /// The robot's inventory after the step.
    pub robot_inventory: Vec<String>,
    /// Each human's burgers so far.
    pub human_burgers: Vec<u32>,
    /// Robot burgers so far.
    pub robot_burgers: u32,
    /// Hash of the full session state after the step.
    pub state_hash: String,
    /// Who played each seat in this step, when a room of the study server
    /// ran it (empty elsewhere, and left out of the line). Not simulated:
    /// replay checks its shape and that a defaulted seat waited.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seats: Vec<SeatRound>,
}

/// Who chose a seat's input in one step of a room.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Controller {
    /// The participant.
    Human,
    /// The robot's model of a compliant human (the seat was empty past its grace, or simulated).
    Bot,
}

/// One seat in one step of a room.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SeatRound {
    /// Who chose the input.
    pub controller: Controller,
    /// No move came by the round's deadline: the seat waited.
    pub defaulted: bool,
    /// The seat's connection drops so far (cumulative).
    pub disconnects: u32,
}

impl SeatRound {
    /// The input a seat that sent nothing takes: the automatic withdrawal
    /// while reaching in, else a wait.
    pub fn default_input(withdrawing: bool) -> HumanInput {
        if withdrawing { HumanInput::None } else { HumanInput::Wait }
    }
}

/// What the players must see before the coming step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdView {
    /// Steps taken so far.
    pub step: u32,
    /// The robot's pose.
    pub robot: Pose,
    /// The robot's move for the coming step.
    pub robot_next: String,
    /// Each human's pose.
    pub humans: Vec<Pose>,
    /// Each human's ingredients, in tray order.
    pub human_inventories: Vec<Vec<String>>,
    /// The robot's ingredients, in tray order.
    pub robot_inventory: Vec<String>,
    /// Each human's burgers.
    pub human_burgers: Vec<u32>,
    /// Robot burgers.
    pub robot_burgers: u32,
    /// Each human's violations.
    pub violations: Vec<u32>,
    /// The advice each human sees for the coming step.
    pub advice: Vec<Advice>,
    /// Per human: its inventory is complete (the marker over its plate).
    pub delivery_markers: Vec<bool>,
    /// A reset just happened: fade to black.
    pub fading: bool,
    /// The robot is delivering.
    pub delivering: bool,
    /// Per human: it is reaching in; its next step is the automatic withdrawal.
    pub withdrawing: Vec<bool>,
}
