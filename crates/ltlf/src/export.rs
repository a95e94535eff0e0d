//! The automaton in Graphviz DOT and as a JSON document.

use std::fmt::Write as _;

use serde::Serialize;

use crate::dfa::Dfa;

impl Dfa {
    /// The automaton in Graphviz DOT, one edge per target with its guard.
    pub fn to_dot(&self) -> String {
        let mut out = String::from("digraph dfa {\n  rankdir=LR;\n  node [shape=circle];\n  init [shape=point];\n");
        for s in self.states() {
            if self.is_accepting(s) {
                let _ = writeln!(out, "  {} [shape=doublecircle];", s.0);
            }
        }
        let _ = writeln!(out, "  init -> 0;");
        for s in self.states() {
            for e in self.edges(s) {
                let label = e.guard.iter().map(|c| c.display(&self.props)).collect::<Vec<_>>().join(" || ");
                let label = label.replace('"', "\\\"");
                let _ = writeln!(out, "  {} -> {} [label=\"{}\"];", s.0, e.target.0, label);
            }
        }
        out.push_str("}\n");
        out
    }

    /// The automaton as a JSON-serialisable document (see [`DfaJson`]).
    pub fn to_json(&self) -> DfaJson {
        DfaJson {
            propositions: self.props.clone(),
            initial: 0,
            accepting: self.accepting_states().iter().map(|s| s.0).collect(),
            states: self
                .states()
                .map(|s| StateJson {
                    id: s.0,
                    accepting: self.is_accepting(s),
                    edges: self
                        .edges(s)
                        .into_iter()
                        .map(|e| EdgeJson {
                            to: e.target.0,
                            guard: e.guard.iter().map(|c| c.literal_names(&self.props)).collect(),
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

/// JSON export of a [`Dfa`]: a guard is a list of cubes, a cube a list of
/// literals (`"a"` or `"!a"`); the empty cube is `true`.
#[derive(Clone, Debug, Serialize)]
pub struct DfaJson {
    /// Propositions in diagram order.
    pub propositions: Vec<String>,
    /// The initial state.
    pub initial: u32,
    /// The accepting states.
    pub accepting: Vec<u32>,
    /// Every state with its edges.
    pub states: Vec<StateJson>,
}

/// One state of a [`DfaJson`].
#[derive(Clone, Debug, Serialize)]
pub struct StateJson {
    /// State number.
    pub id: u32,
    /// Whether it accepts.
    pub accepting: bool,
    /// Edges, one per target, sorted by target.
    pub edges: Vec<EdgeJson>,
}

/// One edge of a [`StateJson`].
#[derive(Clone, Debug, Serialize)]
pub struct EdgeJson {
    /// Target state.
    pub to: u32,
    /// Disjoint cubes of letters leading to `to`.
    pub guard: Vec<Vec<String>>,
}
