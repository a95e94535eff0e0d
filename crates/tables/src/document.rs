//! The tables document: format and version, what it holds, its content
//! hash, and reading it back.

use layout::GridModel;
use serde::{Deserialize, Serialize};

use crate::cube::NamedCube;
use crate::dfa::DfaTable;
use crate::humans::HumansTable;
use crate::mdp::Mdp;
use crate::plan::{Delivery, NextMovePlan};

/// Format name in [`Tables::format`].
pub const FORMAT: &str = "adviser-tables";
/// Current format version (2: the NextMove advice is a policy, and advice
/// covers accepting DFA states; 3: the DFA's transitions are its shared
/// decision diagram, not the cubes of its paths, which grow exponentially
/// with the task's `G` conjuncts).
pub const VERSION: u32 = 3;

/// The version of tables with several humans (they add [`Tables::humans`]);
/// one-human tables are still written as [`VERSION`], byte for byte as
/// before, so every earlier reader still reads them.
pub const VERSION_HUMANS: u32 = 4;

/// The versions this build reads: version 2 tables (recorded sessions'
/// tables) still load, replay and play.
pub const READABLE_VERSIONS: [u32; 3] = [2, 3, 4];

/// Scenario identity.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScenarioInfo {
    /// Scenario id.
    pub id: String,
    /// Title.
    pub title: String,
    /// The task formula as written.
    pub formula: String,
}

/// Proposition lists.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Propositions {
    /// The DFA's propositions in bit order.
    pub dfa: Vec<String>,
    /// The robot's propositions (bits of robot state labels).
    pub robot: Vec<String>,
    /// The human propositions of the game (bits of human valuations).
    pub human: Vec<String>,
}

/// How a player-1 node's action was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Guarantee {
    /// Almost-sure winning under the assumptions.
    Winning,
    /// Outside the assumption-winning region, but cooperation can still win: a cooperative progress move.
    Cooperative,
    /// The task can no longer be achieved.
    Lost,
    /// The DFA already accepts (the delivery plan takes over).
    Accepted,
}

/// The robot's choice at a player-1 node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrategyEntry {
    /// Robot state.
    pub robot: u32,
    /// DFA state.
    pub dfa: u32,
    /// Action index in the robot state's action list.
    pub action: u32,
    /// How it was chosen.
    pub guarantee: Guarantee,
}

/// Advice at a player-2 node (robot state, its chosen action, DFA state).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AdviceEntry {
    /// Robot state.
    pub robot: u32,
    /// Action index.
    pub action: u32,
    /// DFA state.
    pub dfa: u32,
    /// Safety advice: the human must not make any of these true (a minimal prime cover).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub forbidden: Vec<NamedCube>,
    /// Fairness advice: the human should eventually choose one of these (a minimal prime cover per fair edge).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub encouraged: Vec<NamedCube>,
}

/// Counts of a synthesis run (no timings: tables are byte-identical).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// States of the minimal DFA.
    pub dfa_states: usize,
    /// Robot decision states.
    pub robot_states: usize,
    /// Robot actions over all states.
    pub robot_actions: usize,
    /// Def. 9 states reachable from the initial state before any assumption.
    pub states: StateCounts,
    /// Likewise, with the safety edges removed.
    pub states_after_safety: StateCounts,
    /// Grouped player-2 edges (all valuations with the same successor distribution are one edge).
    pub player2_edges: usize,
    /// Player-2 edges per valuation (Def. 9).
    pub player2_valuation_edges: u64,
    /// Grouped player-2 edges in the safety assumption.
    pub safety_edges: usize,
    /// Player-2 nodes with safety advice.
    pub safety_states: usize,
    /// Grouped player-2 edges in the fairness assumption.
    pub fairness_edges: usize,
    /// Candidates the fairness search started from.
    pub fairness_candidates: usize,
    /// Whether the fairness set is a proven minimum (`null` without `--exact-fairness`).
    pub fairness_proven_minimum: Option<bool>,
    /// The robot wins without any assumption.
    pub robot_wins_alone: bool,
    /// Steps of the NextMove cycle (`null` when there is none).
    pub next_move_cycle_steps: Option<usize>,
    /// Steps of the NextMove prefix before the cycle.
    pub next_move_prefix_steps: Option<usize>,
    /// `bounded` when the NextMove plan is the bounded planner's (absent:
    /// the exact planner's, or no plan).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_move_planner: Option<String>,
    /// Worst-case expected robot steps from the initial state to acceptance under the assumptions.
    pub expected_steps: Option<f64>,
}

/// Player counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StateCounts {
    /// Player-1 states.
    pub player1: usize,
    /// Player-2 states.
    pub player2: usize,
    /// Random states (one per player-2 state and human valuation).
    pub random: u64,
}

/// Everything the game needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tables {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version, [`VERSION`].
    pub version: u32,
    /// `fnv1a64:<hex>` of the document with this field empty.
    pub content_hash: String,
    /// Scenario identity.
    pub scenario: ScenarioInfo,
    /// Propositions.
    pub propositions: Propositions,
    /// The kitchen, for grid scenarios.
    pub kitchen: Option<GridModel>,
    /// The robot MDP.
    pub robot: Mdp,
    /// The task DFA.
    pub dfa: DfaTable,
    /// The robot's strategy, sorted by (robot, dfa).
    pub strategy: Vec<StrategyEntry>,
    /// Advice per player-2 node (only nodes with advice), sorted by (robot, action, dfa).
    pub advice: Vec<AdviceEntry>,
    /// The delivery plan after acceptance.
    pub delivery: Option<Delivery>,
    /// The NextMove plan.
    pub next_move: Option<NextMovePlan>,
    /// Why there is no NextMove plan, if there is none.
    pub next_move_error: Option<String>,
    /// Counts.
    pub summary: Summary,
    /// With several humans: the advice split per human (version 4 only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub humans: Option<HumansTable>,
}

/// The format and version, read before the rest.
#[derive(Deserialize)]
struct Head {
    format: String,
    version: u32,
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// 64-bit FNV-1a.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV_OFFSET, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// A writer that folds what it is given into a running FNV-1a hash.
struct Fnv1a64(u64);

impl std::io::Write for Fnv1a64 {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 = buf.iter().fold(self.0, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3));
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Why tables could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TablesError {
    /// Not JSON of the expected shape.
    #[error("not adviser tables: {0}")]
    Json(#[from] serde_json::Error),
    /// Another format or version.
    #[error("unsupported tables format `{0}` version {1} (this build reads `{FORMAT}` versions 2 and 3)")]
    Version(String, u32),
    /// The content hash does not match.
    #[error("tables content hash mismatch: file says {stored}, content is {computed}")]
    Hash {
        /// As stored.
        stored: String,
        /// As computed.
        computed: String,
    },
}

impl Tables {
    /// The content hash of these tables (computed with `content_hash` empty).
    pub fn compute_hash(&self) -> String {
        let mut t = self.clone();
        t.seal();
        t.content_hash
    }

    /// Set `content_hash` from the content.
    pub fn seal(&mut self) {
        self.content_hash = String::new();
        // Hash the serialisation as it is written, without holding it.
        let mut h = Fnv1a64(FNV_OFFSET);
        serde_json::to_writer(&mut h, &self).expect("tables serialise");
        self.content_hash = format!("fnv1a64:{:016x}", h.0);
    }

    /// The compact JSON document (with a trailing newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).expect("tables serialise");
        s.push('\n');
        s
    }

    /// Read tables as [`Tables::to_json`] wrote them, checking the content
    /// hash on the text itself (no re-serialisation: the browser game's way,
    /// which keeps the serialiser out of its wasm). Any change to the text,
    /// reformatting included, is a hash mismatch.
    pub fn from_json_as_written(src: &str) -> Result<Tables, TablesError> {
        let head: Head = serde_json::from_str(src)?;
        if head.format != FORMAT || !READABLE_VERSIONS.contains(&head.version) {
            return Err(TablesError::Version(head.format, head.version));
        }
        let body = src.strip_suffix('\n').unwrap_or(src);
        const KEY: &str = "\"content_hash\":\"";
        let computed = match body.find(KEY) {
            Some(at) => {
                let from = at + KEY.len();
                let to = body[from..].find('"').map_or(body.len(), |i| from + i);
                let mut h = fnv1a64(&body.as_bytes()[..from]);
                for &b in &body.as_bytes()[to..] {
                    h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
                }
                format!("fnv1a64:{h:016x}")
            }
            None => String::new(),
        };
        let t: Tables = serde_json::from_str(src)?;
        if computed != t.content_hash {
            return Err(TablesError::Hash { stored: t.content_hash, computed });
        }
        Ok(t)
    }

    /// Read tables and check format, version and content hash.
    pub fn from_json(src: &str) -> Result<Tables, TablesError> {
        let head: Head = serde_json::from_str(src)?;
        if head.format != FORMAT || !READABLE_VERSIONS.contains(&head.version) {
            return Err(TablesError::Version(head.format, head.version));
        }
        let t: Tables = serde_json::from_str(src)?;
        let computed = t.compute_hash();
        if computed != t.content_hash {
            return Err(TablesError::Hash { stored: t.content_hash, computed });
        }
        Ok(t)
    }
}
