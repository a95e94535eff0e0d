//! The robot's delivery plan and the NextMove advice: a policy over the
//! joint state, stored compactly, and its nominal run.

use layout::{HumanMove, Pose};
use serde::{Deserialize, Serialize};

use crate::mdp::RobotStateId;

/// The NextMove policy: the advised human move in each joint state of robot
/// state, DFA state, delivery phase, human pose, human inventory and round
/// progress (the synthesis crate's `plan::next_move` computes it), stored compactly: the sorted
/// keys of [`MovePolicy::key`] as gaps, then one letter per key.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MovePolicy {
    /// DFA states (a factor of the key).
    pub dfa_states: u32,
    /// Trays (the inventory's bits in the key).
    pub trays: u32,
    /// The human's poses; the key holds an index into this list.
    pub poses: Vec<layout::Pose>,
    /// The gaps between consecutive sorted keys (the first from 0), each a
    /// base-32 number whose digits are `0-9a-v` but for the last, `A-Z` then
    /// `!#$%&*` (so every gap ends at a capital or a sign).
    pub keys: String,
    /// The advised move per key: `u d l r` to move, `U D L R` to reach into
    /// the tray or plate that way, `w` to wait, `x` to withdraw.
    pub moves: String,
}

const GAP_DIGITS: &[u8; 32] = b"0123456789abcdefghijklmnopqrstuv";
const GAP_LAST: &[u8; 32] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZ!#$%&*";

/// Why a [`MovePolicy`] could not be decoded.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("malformed NextMove policy: {0}")]
pub struct PolicyError(pub String);

impl MovePolicy {
    /// The key of a joint state (`pose` an index into [`MovePolicy::poses`],
    /// `progress` 0..=2: bit 0 the robot delivered, bit 1 the human made a
    /// burger in this round).
    pub fn key(&self, robot: u32, dfa: u32, delivering: bool, pose: u32, inventory: u32, progress: u8) -> u64 {
        let phase = (robot as u64 * self.dfa_states as u64 + dfa as u64) * 2 + u64::from(delivering);
        ((phase * self.poses.len() as u64 + pose as u64) * 3 + progress as u64) << self.trays | inventory as u64
    }

    /// The letter of a move.
    pub fn letter(m: layout::HumanMove) -> char {
        use layout::{Dir, HumanMove};
        let d = |d: Dir| match d {
            Dir::Up => 'u',
            Dir::Down => 'd',
            Dir::Left => 'l',
            Dir::Right => 'r',
        };
        match m {
            HumanMove::Move(x) => d(x),
            HumanMove::Reach(x) => d(x).to_ascii_uppercase(),
            HumanMove::Wait => 'w',
            HumanMove::Withdraw => 'x',
        }
    }

    /// The move of a letter.
    pub fn move_of(c: char) -> Option<layout::HumanMove> {
        use layout::{Dir, HumanMove};
        let d = match c.to_ascii_lowercase() {
            'u' => Dir::Up,
            'd' => Dir::Down,
            'l' => Dir::Left,
            'r' => Dir::Right,
            'w' => return Some(HumanMove::Wait),
            'x' => return Some(HumanMove::Withdraw),
            _ => return None,
        };
        Some(if c.is_ascii_uppercase() { HumanMove::Reach(d) } else { HumanMove::Move(d) })
    }

    /// Encode sorted `(key, move)` pairs.
    pub fn encode(
        dfa_states: u32,
        trays: u32,
        poses: Vec<layout::Pose>,
        entries: &[(u64, layout::HumanMove)],
    ) -> MovePolicy {
        let mut keys = String::new();
        let mut moves = String::with_capacity(entries.len());
        let mut prev = 0u64;
        for &(k, m) in entries {
            debug_assert!(k >= prev, "sorted keys");
            let mut gap = k - prev;
            prev = k;
            let mut digits = vec![GAP_LAST[(gap & 31) as usize]];
            gap >>= 5;
            while gap > 0 {
                digits.push(GAP_DIGITS[(gap & 31) as usize]);
                gap >>= 5;
            }
            digits.reverse();
            keys.push_str(std::str::from_utf8(&digits).expect("ascii"));
            moves.push(MovePolicy::letter(m));
        }
        MovePolicy { dfa_states, trays, poses, keys, moves }
    }

    /// The sorted keys and their moves.
    pub fn decode(&self) -> Result<(Vec<u64>, Vec<layout::HumanMove>), PolicyError> {
        let mut keys = Vec::with_capacity(self.moves.len());
        let (mut acc, mut prev) = (0u64, 0u64);
        for b in self.keys.bytes() {
            let (digit, last) = if let Some(i) = GAP_DIGITS.iter().position(|&d| d == b) {
                (i as u64, false)
            } else if let Some(i) = GAP_LAST.iter().position(|&d| d == b) {
                (i as u64, true)
            } else {
                return Err(PolicyError(format!("unexpected character {:?} in the keys", b as char)));
            };
            acc = acc
                .checked_mul(32)
                .and_then(|a| a.checked_add(digit))
                .ok_or_else(|| PolicyError("key overflow".into()))?;
            if last {
                prev = prev.checked_add(acc).ok_or_else(|| PolicyError("key overflow".into()))?;
                keys.push(prev);
                acc = 0;
            }
        }
        if acc != 0 {
            return Err(PolicyError("the keys end inside a gap".into()));
        }
        let moves: Vec<layout::HumanMove> = self
            .moves
            .chars()
            .map(|c| MovePolicy::move_of(c).ok_or_else(|| PolicyError(format!("unexpected move letter {c:?}"))))
            .collect::<Result<_, _>>()?;
        if moves.len() != keys.len() {
            return Err(PolicyError(format!("{} keys but {} moves", keys.len(), moves.len())));
        }
        Ok((keys, moves))
    }
}

/// The robot's delivery plan: per robot state, the action to take, or `None`
/// when the plate cannot be reached almost surely from there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Delivery {
    /// Action index per robot state.
    pub action: Vec<Option<u32>>,
    /// Robot states that deliver (labelled `delivery_r`).
    pub delivery_states: Vec<RobotStateId>,
}

/// One step of the NextMove plan's nominal run and the state it leads to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanStep {
    /// The advised human move (`up`, `reach-down`, `wait`, `withdraw`, ...).
    pub human_move: HumanMove,
    /// The robot's action in this step (its name).
    pub robot_action: String,
    /// The human's pose after the step.
    pub human: Pose,
    /// The robot's state after the step.
    pub robot: RobotStateId,
    /// The DFA state after the step (the restarted task's after a delivery).
    pub dfa: Option<u32>,
    /// The human delivers a burger in this step.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub human_burger: bool,
    /// The robot delivers in this step (the task restarts).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub robot_delivers: bool,
}

/// The NextMove advice: a policy over the joint state, and its nominal run
/// from the initial state (a prefix, then a cycle repeated forever).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NextMovePlan {
    /// The nominal run's steps from the initial state to the start of its cycle.
    pub prefix: Vec<PlanStep>,
    /// The nominal run's cycle.
    pub cycle: Vec<PlanStep>,
    /// The robot is stochastic: the nominal run resolves each robot action to
    /// its most likely outcome (the policy covers every outcome).
    pub nominal: bool,
    /// The advised move in every joint state the game can reach without a
    /// violation (the exact planner's; absent from a bounded plan, whose
    /// moves the kitchen computes as it steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<MovePolicy>,
    /// How a bounded plan was made; absent: the exact planner made the policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounded: Option<BoundedPlanner>,
}

impl NextMovePlan {
    /// Which planner made the plan: `exact` or `bounded`.
    pub fn planner(&self) -> &'static str {
        if self.bounded.is_some() { "bounded" } else { "exact" }
    }
}

/// The bounded NextMove planner's record in the tables: it keeps no
/// policy table (its joint states are what outgrows the exact one); the
/// kitchen decides each advised move as it steps, from the tables' safety
/// advice, fairness advice and the human's walking distances (see the
/// kitchen crate's `bounded` module).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoundedPlanner {
    /// The rule, by name: [`BOUNDED_RULE`].
    pub rule: String,
    /// The exact planner's state budget when it was tried (0: not tried).
    pub exact_budget: usize,
    /// Why the exact planner gave no policy.
    pub exact_error: String,
}

/// The bounded planner's rule (its version): among the moves the safety
/// advice allows, the one that shortens most the walk still ahead (to the
/// tray the robot asks help at; else through the missing ingredients to the
/// plate, ordered by nearest neighbour improved by 2-opt), ties to the
/// first in move order.
pub const BOUNDED_RULE: &str = "safe-step-on-2opt-tour/1";

/// The bounded planner's rule with several humans (its version): each
/// human the cheapest move (as in [`BOUNDED_RULE`], over its own walk) that
/// its own part of the split allows, the one human asked to help (the
/// nearest) first and then the others in the step's priority order, never
/// onto a cell another human stands on or is advised onto.
pub const BOUNDED_CROWD_RULE: &str = "split-safe-steps-on-2opt-tours/1";
