//! The automaton in Graphviz DOT, as a JSON document, and as its bare
//! shared decision diagram ([`Diagram`], for runtime tables).

use std::fmt::Write as _;

use serde::Serialize;

use crate::dd::Ref;
use crate::dfa::Dfa;

/// The shared transition diagram of a [`Dfa`] in a canonical, compact form:
/// the nodes reachable from the states' roots, children before parents,
/// numbered in the order a depth-first walk from the roots (state order,
/// `false` branch first) finishes them. A reference is a node index, or
/// [`Diagram::LEAF`] `| state` for a terminal. Its size grows with the
/// diagram, not with the number of paths (the cubes of [`Dfa::edges`]).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagram {
    /// Per node, `[proposition, reference if false, reference if true]`.
    pub nodes: Vec<[u32; 3]>,
    /// Per state, the reference of its transition function.
    pub roots: Vec<u32>,
}

impl Diagram {
    /// The tag of a terminal reference (the low bits are the state).
    pub const LEAF: u32 = 1 << 31;
}

impl Dfa {
    /// The transition diagram in canonical form (see [`Diagram`]).
    pub fn diagram(&self) -> Diagram {
        let mut index = vec![u32::MAX; self.nodes.len()];
        let mut nodes: Vec<[u32; 3]> = Vec::new();
        let mut roots = Vec::with_capacity(self.roots.len());
        let enc = |r: Ref, index: &[u32]| if r.is_leaf() { Diagram::LEAF | r.payload() } else { index[r.index()] };
        for &root in &self.roots {
            // Iterative post-order walk: (node, children done).
            let mut stack: Vec<(Ref, bool)> = vec![(root, false)];
            while let Some((r, done)) = stack.pop() {
                if r.is_leaf() || index[r.index()] != u32::MAX {
                    continue;
                }
                let nd = self.nodes[r.index()];
                if done {
                    index[r.index()] = nodes.len() as u32;
                    nodes.push([nd.var, enc(nd.lo, &index), enc(nd.hi, &index)]);
                } else {
                    stack.push((r, true));
                    stack.push((nd.hi, false));
                    stack.push((nd.lo, false));
                }
            }
            roots.push(enc(root, &index));
        }
        Diagram { nodes, roots }
    }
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
