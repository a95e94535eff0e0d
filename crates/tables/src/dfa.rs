//! The task DFA as the tables carry it, and stepping it at runtime.

use serde::{Deserialize, Serialize};

/// A reference in [`DfaTable::nodes`] and [`DfaTable::roots`] with this bit
/// set is a state, not a node (the same encoding as the LTLf crate's
/// diagram, which the synthesis crate checks).
pub const LEAF: u32 = 1 << 31;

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
/// diagram (`nodes`, `roots`, as the LTLf crate's `Diagram`), in version 2 its edges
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

impl DfaTable {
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
        while r & LEAF == 0 {
            let [var, lo, hi] = *self.nodes.get(r as usize)?;
            r = if var < 64 && letter >> var & 1 == 1 { hi } else { lo };
        }
        Some(r & !LEAF)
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
        let ok = |r: u32, below: u32| if r & LEAF != 0 { r & !LEAF < n } else { r < below };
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
