//! Several humans: the advice split per human, duties and what a split costs.

use serde::{Deserialize, Serialize};

use crate::cube::NamedCube;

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
