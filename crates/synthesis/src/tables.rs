//! The advice tables: one versioned JSON document with everything the game
//! needs at runtime, byte-identical for the same scenario, with a content hash.
//! This module is the whole wire schema: every type serialised into the
//! tables is defined here ([`crate::plan`] computes the plans, it does not
//! define their form).

use layout::{GridModel, HumanMove, Pose};
use serde::{Deserialize, Serialize};

use crate::assume::Guarantee;
use crate::cover::BitCube;
use crate::mdp::{Mdp, RobotStateId};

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

/// A cube with its literals by proposition name.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NamedCube {
    /// Propositions that must be true.
    pub pos: Vec<String>,
    /// Propositions that must be false.
    pub neg: Vec<String>,
}

impl NamedCube {
    /// From a bit cube over `names`.
    pub fn from_bits(c: BitCube, names: &[String]) -> NamedCube {
        let (pos, neg) = c.split_names(names);
        NamedCube { pos, neg }
    }

    /// Whether the set of true propositions `truth` satisfies the cube.
    pub fn holds(&self, truth: impl Fn(&str) -> bool) -> bool {
        self.pos.iter().all(|p| truth(p)) && self.neg.iter().all(|p| !truth(p))
    }

    /// `a && !b`, or `true`.
    pub fn display(&self) -> String {
        let lits: Vec<String> = self.pos.iter().cloned().chain(self.neg.iter().map(|n| format!("!{n}"))).collect();
        if lits.is_empty() { "true".to_string() } else { lits.join(" && ") }
    }
}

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

/// One DFA edge: target and guard as disjoint cubes over the DFA propositions.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DfaEdge {
    /// Target state.
    pub target: u32,
    /// Guard cubes (disjoint), each `[care, value]`: a letter `l` (bit `i` =
    /// DFA proposition `i`) is in the cube when `l & care == value`.
    pub cubes: Vec<[u64; 2]>,
}

/// The task DFA, for stepping at runtime: in version 3 its shared decision
/// diagram (`nodes`, `roots`, as [`ltlf::Diagram`]), in version 2 its edges
/// as cubes (`states`). Exactly one of the two is present.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DfaTable {
    /// Propositions in bit order.
    pub propositions: Vec<String>,
    /// Initial state.
    pub initial: u32,
    /// Accepting states.
    pub accepting: Vec<u32>,
    /// Version 2: per state, its edges.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub states: Vec<Vec<DfaEdge>>,
    /// Version 3: the diagram's nodes, `[proposition, if false, if true]`,
    /// children before parents; a reference with bit 31 set is a state.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<[u32; 3]>,
    /// Version 3: per state, the reference of its transition function.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub roots: Vec<u32>,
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

/// Several humans: who controls which propositions, the advice split per
/// human in each sound order, and what the split costs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumansTable {
    /// Per human (`h1`, `h2`, ...), its propositions of `propositions.human`.
    pub propositions: Vec<Vec<String>>,
    /// The sound orders (humans by index from 0, first the one that gets the
    /// most), the fixed priority `h1, h2, ..` first when it is sound.
    pub orders: Vec<Vec<u32>>,
    /// Whether any of `orders` may be chosen at any step (a rotating or
    /// nearest-first priority).
    pub mixed_sound: bool,
    /// Rotations refused because their split breaks the robot's guarantee.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub refused: Vec<RefusedOrder>,
    /// Every distinct per-human cover of what a human must not do (cover 0
    /// is empty: nothing forbidden), in order of first use by `advice`.
    pub covers: Vec<Vec<NamedCube>>,
    /// Per advised player-2 node, sorted by (robot, action, dfa) like `advice`.
    pub advice: Vec<SplitEntry>,
    /// Per human, what it is advised (in the first order).
    pub report: Vec<HumanReport>,
    /// Per order of `orders`, what the split costs.
    pub costs: Vec<OrderCost>,
}

/// A rotation whose split was refused, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RefusedOrder {
    /// The order (humans by index from 0).
    pub order: Vec<u32>,
    /// The explanation.
    pub reason: String,
}

/// The split advice at one player-2 node.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitEntry {
    /// Robot state.
    pub robot: u32,
    /// Robot action.
    pub action: u32,
    /// DFA state.
    pub dfa: u32,
    /// Per order of [`HumansTable::orders`] (a single entry when the joint
    /// set is a product, the split then being exact in every order), per
    /// human: the index in [`HumansTable::covers`] of what it must not do.
    pub forbidden: Vec<Vec<u32>>,
    /// Per entry of `forbidden`: joint valuations the joint assumption
    /// allowed and the split forbids (all zero when exact).
    pub lost: Vec<u64>,
    /// Per fairness edge at the node, the ways of meeting it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub duties: Vec<Vec<DutyEntry>>,
}

impl SplitEntry {
    /// Whether the joint set is itself a product.
    pub fn exact(&self) -> bool {
        self.lost.iter().all(|&l| l == 0)
    }

    /// The per-human cover indices in order `o` (an index into `orders`).
    pub fn forbidden_in(&self, o: usize) -> &[u32] {
        &self.forbidden[o.min(self.forbidden.len() - 1)]
    }
}

impl HumansTable {
    /// The report `adviser synth --json` (and the Python summary) gives as
    /// `humans`: per human, per order (humans by name), refusals, mixing.
    pub fn report_json(&self) -> serde_json::Value {
        let name = |h: u32| format!("h{}", h + 1);
        serde_json::json!({
            "per_human": self.report,
            "orders": self.costs.iter().map(|c| serde_json::json!({
                "order": c.order.iter().map(|&h| name(h)).collect::<Vec<_>>(),
                "restricted_states": c.restricted_states,
                "lost_valuations": c.lost_valuations,
                "removed_edges": c.removed_edges,
            })).collect::<Vec<_>>(),
            "refused": self.refused,
            "mixed_sound": self.mixed_sound,
        })
    }

    /// What human `h` must not do at `entry` in order `o`.
    pub fn forbidden(&self, entry: &SplitEntry, o: usize, h: usize) -> &[NamedCube] {
        &self.covers[entry.forbidden_in(o)[h] as usize]
    }

    /// Why the section is malformed, if it is: a cover index out of range,
    /// an entry without one cover per human, an order that is not a
    /// permutation of the humans.
    pub fn check(&self) -> Result<(), String> {
        let k = self.propositions.len();
        for o in &self.orders {
            let mut seen = o.clone();
            seen.sort_unstable();
            if seen != (0..k as u32).collect::<Vec<_>>() {
                return Err(format!("order {o:?} is not a permutation of {k} humans"));
            }
        }
        if self.orders.is_empty() {
            return Err("no sound order".into());
        }
        for e in &self.advice {
            let per_order = e.forbidden.len() == 1 || e.forbidden.len() == self.orders.len();
            if !per_order || e.lost.len() != e.forbidden.len() {
                return Err(format!("split entry {},{},{} has {} orders", e.robot, e.action, e.dfa, e.forbidden.len()));
            }
            for f in &e.forbidden {
                if f.len() != k || f.iter().any(|&c| c as usize >= self.covers.len()) {
                    return Err(format!("split entry {},{},{} is malformed", e.robot, e.action, e.dfa));
                }
            }
            if e.duties.iter().flatten().any(|d| d.humans.iter().any(|&h| h as usize >= k)) {
                return Err(format!("a duty at {},{},{} names no human", e.robot, e.action, e.dfa));
            }
        }
        Ok(())
    }
}

/// One way of meeting a fairness duty: the humans (by index from 0) whose
/// propositions the cube mentions; several meet it together.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DutyEntry {
    /// The humans.
    pub humans: Vec<u32>,
    /// The cube.
    pub cube: NamedCube,
}

/// Per human: what it is advised, in the first order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct HumanReport {
    /// `h1`, `h2`, ...
    pub human: String,
    /// Its propositions.
    pub propositions: Vec<String>,
    /// Player-2 states where it is told something (a prohibition or a duty).
    pub advised_states: usize,
    /// Of those, where the joint set is a product.
    pub exact_states: usize,
    /// Of those, where the split forbids more than the joint assumption.
    pub restricted_states: usize,
    /// Joint valuations over its restricted states that the joint
    /// assumption allowed and the split forbids.
    pub lost_valuations: u64,
    /// Player-2 states where it can meet a fairness duty.
    pub duty_states: usize,
}

/// What one order's split costs.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OrderCost {
    /// The order (humans by index from 0).
    pub order: Vec<u32>,
    /// Player-2 states where the split forbids more than the joint assumption.
    pub restricted_states: usize,
    /// Joint valuations over all those states that the joint assumption
    /// allowed and the split forbids.
    pub lost_valuations: u64,
    /// Player-2 edges the split removes beyond the joint assumption.
    pub removed_edges: usize,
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

impl DfaTable {
    /// From an automaton, in the current version's form.
    pub fn of(dfa: &ltlf::Dfa) -> DfaTable {
        let d = dfa.diagram();
        DfaTable {
            propositions: dfa.propositions().to_vec(),
            initial: dfa.initial().0,
            accepting: dfa.accepting_states().iter().map(|s| s.0).collect(),
            states: Vec::new(),
            nodes: d.nodes,
            roots: d.roots,
        }
    }

    /// Number of states.
    pub fn num_states(&self) -> usize {
        if self.roots.is_empty() { self.states.len() } else { self.roots.len() }
    }

    /// The successor of `q` on `letter`, or `None` if no edge matches (malformed tables).
    pub fn step(&self, q: u32, letter: u64) -> Option<u32> {
        if self.roots.is_empty() {
            return self
                .states
                .get(q as usize)?
                .iter()
                .find(|e| e.cubes.iter().any(|&[care, value]| letter & care == value))
                .map(|e| e.target);
        }
        let mut r = *self.roots.get(q as usize)?;
        // Children come before parents ([`DfaTable::check`]), so this ends.
        while r & ltlf::Diagram::LEAF == 0 {
            let [var, lo, hi] = *self.nodes.get(r as usize)?;
            r = if var < 64 && letter >> var & 1 == 1 { hi } else { lo };
        }
        Some(r & !ltlf::Diagram::LEAF)
    }

    /// Why the automaton is malformed, if it is: a state, initial or
    /// accepting, out of range; a diagram reference to a later node (which
    /// could loop) or to no state; both or neither representation.
    pub fn check(&self) -> Result<(), String> {
        let n = self.num_states() as u32;
        if n == 0 {
            return Err("the DFA has no states".into());
        }
        let has_diagram = !self.nodes.is_empty() || !self.roots.is_empty();
        if !self.states.is_empty() && has_diagram {
            return Err("the DFA has both edges and a diagram".into());
        }
        if self.initial >= n || self.accepting.iter().any(|&a| a >= n) {
            return Err("a DFA state out of range".into());
        }
        let ok =
            |r: u32, below: u32| if r & ltlf::Diagram::LEAF != 0 { r & !ltlf::Diagram::LEAF < n } else { r < below };
        for (i, &[var, lo, hi]) in self.nodes.iter().enumerate() {
            if var as usize >= self.propositions.len() || !ok(lo, i as u32) || !ok(hi, i as u32) {
                return Err(format!("DFA diagram node {i} is malformed"));
            }
        }
        if self.roots.iter().any(|&r| !ok(r, self.nodes.len() as u32)) {
            return Err("a DFA diagram root is malformed".into());
        }
        if self.states.iter().flatten().any(|e| e.target >= n) {
            return Err("a DFA edge target out of range".into());
        }
        Ok(())
    }

    /// The letter in which exactly the propositions for which `truth` holds are true.
    pub fn letter(&self, truth: impl Fn(&str) -> bool) -> u64 {
        self.propositions.iter().enumerate().filter(|(_, p)| truth(p)).fold(0, |acc, (i, _)| acc | 1 << i)
    }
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

/// The NextMove policy: the advised human move in each joint state of robot
/// state, DFA state, delivery phase, human pose, human inventory and round
/// progress (see [`crate::plan::next_move`]), stored compactly: the sorted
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
    /// violation.
    pub policy: MovePolicy,
}
