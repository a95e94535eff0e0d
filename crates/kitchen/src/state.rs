//! The full state of a session: the robot's phase, both poses and
//! inventories, the round's progress, the random generator, the counters,
//! and the state hash every step record carries.

use layout::{Inventory, Pose, Target};
use serde::{Deserialize, Serialize};
use tables::RobotStateId;
use tables::fnv1a64;

/// What the robot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Working on the task; the DFA state.
    Task(u32),
    /// The task is done; walking to the plate to deliver. The DFA state (the
    /// accepting one, or where a step after acceptance led): the task's
    /// safety, and so its advice, holds on the way too.
    Delivering(u32),
}

/// Running totals of a session.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Counters {
    /// Steps taken.
    pub steps: u32,
    /// Violations (per the condition's rule).
    pub violations: u32,
    /// Collisions (both reached into the same non-help tray).
    pub collisions: u32,
    /// Human burgers delivered.
    pub human_burgers: u32,
    /// Robot burgers delivered.
    pub robot_burgers: u32,
    /// Steps in which advice was shown.
    pub advice_shown: u32,
    /// Steps in which shown advice was followed.
    pub advice_followed: u32,
}

/// The full state of a session (everything the next step depends on).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct State {
    /// Robot decision state.
    pub robot: RobotStateId,
    /// Task or delivery.
    pub phase: Phase,
    /// Where the human is.
    pub human: Pose,
    /// Both inventories.
    pub human_inventory: Inventory,
    /// The robot's inventory.
    pub robot_inventory: Inventory,
    /// The NextMove round's progress: bit 0 the robot delivered, bit 1 the
    /// human made a burger (both: a new round, 0).
    pub progress: u8,
    /// The random generator's state (robot action outcomes).
    pub rng: u64,
    /// A reset happened in the last step (the screen fades).
    pub fading: bool,
    /// Totals.
    pub counters: Counters,
}

impl State {
    /// A 64-bit FNV-1a hash over a fixed little-endian encoding of every field.
    pub fn hash(&self) -> String {
        let c = &self.counters;
        let (phase, q) = match self.phase {
            Phase::Task(q) => (0u32, q),
            Phase::Delivering(q) => (1, q),
        };
        let reach = match self.human.reach {
            None => 0u32,
            Some(Target::Plate) => 1,
            Some(Target::Tray(t)) => 2 + t.0 as u32,
        };
        let words: [u64; 16] = [
            self.robot.0 as u64,
            phase as u64,
            q as u64,
            self.human.pos.x as u64 | (self.human.pos.y as u64) << 8 | (reach as u64) << 16,
            self.human_inventory.0 as u64,
            self.robot_inventory.0 as u64,
            self.progress as u64,
            self.rng,
            self.fading as u64,
            c.steps as u64,
            c.violations as u64,
            c.collisions as u64,
            c.human_burgers as u64,
            c.robot_burgers as u64,
            c.advice_shown as u64,
            c.advice_followed as u64,
        ];
        let mut bytes = [0u8; 128];
        for (i, w) in words.iter().enumerate() {
            bytes[i * 8..i * 8 + 8].copy_from_slice(&w.to_le_bytes());
        }
        format!("{:016x}", fnv1a64(&bytes))
    }
}
