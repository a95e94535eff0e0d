//! The [`Dfa`] type: a minimal complete automaton with symbolic transitions,
//! its ids, cubes and edges, and its queries (stepping, runs, edges,
//! successors, emptiness, shortest words).
//!
//! Transitions are symbolic: each state has the root of a decision diagram
//! over the propositions whose terminals are states, and all states share one
//! node store. Nothing enumerates the `2^|AP|` letters. Construction lives in
//! `builder`, `direct` and `compose`, minimisation in `minimize`, products in
//! `product`, DOT and JSON in `export`.
//!
//! **Invariant:** a [`Dfa`] is minimal and complete, its states are numbered
//! in a canonical order (breadth-first from the initial state, successors in
//! the order a depth-first walk of the shared diagram meets them, `false`
//! branch first), and its diagram is reduced and shared. Two equivalent formulas built with the same proposition order
//! therefore give equal `Dfa`s (and byte-identical exports).

use std::collections::VecDeque;

use serde::Serialize;

use crate::dd::{self, FxHashMap, Node, Ref};

/// A state of a [`Dfa`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct StateId(pub u32);

/// A proposition, by its index in [`Dfa::propositions`] (also its bit in a
/// valuation bitmask).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct PropId(pub u32);

/// A conjunction of literals: `(proposition, required value)`, sorted by
/// proposition. The empty cube is `true`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cube {
    /// The literals, sorted by proposition.
    pub literals: Vec<(PropId, bool)>,
}

impl Cube {
    /// Whether the valuation `letter` (bit `i` = proposition `i`) satisfies
    /// the cube.
    pub fn contains(&self, letter: u64) -> bool {
        self.literals.iter().all(|&(p, v)| bit(letter, p.0) == v)
    }

    /// The smallest valuation in the cube: don't-cares are false.
    pub fn witness(&self) -> u64 {
        self.literals.iter().filter(|l| l.1 && l.0.0 < 64).fold(0, |acc, l| acc | 1 << l.0.0)
    }

    /// The cube's literals as strings (`a`, `!b`) with names from `props`.
    pub fn literal_names(&self, props: &[String]) -> Vec<String> {
        self.literals
            .iter()
            .map(|&(p, v)| {
                let name = props.get(p.0 as usize).map_or("?", String::as_str);
                if v { name.to_string() } else { format!("!{name}") }
            })
            .collect()
    }

    /// The cube as a formula string (`a && !b`, or `true`).
    pub fn display(&self, props: &[String]) -> String {
        if self.literals.is_empty() {
            return "true".to_string();
        }
        self.literal_names(props).join(" && ")
    }
}

#[inline]
fn bit(letter: u64, var: u32) -> bool {
    var < 64 && letter >> var & 1 == 1
}

/// The edges from one state to one target: the letters that lead there, as a
/// disjoint cover of cubes (the paths of the decision diagram).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    /// The target state.
    pub target: StateId,
    /// Pairwise disjoint cubes whose union is the set of letters to `target`.
    pub guard: Vec<Cube>,
}

/// A minimal complete deterministic finite automaton over valuations of its
/// propositions, with transitions as one shared decision diagram.
///
/// Methods taking a [`StateId`] panic if it is not a state of this automaton
/// (like slice indexing); ids from [`Dfa::states`], [`Dfa::step`] and
/// [`Dfa::edges`] of the same automaton are always valid.
///
/// Equality compares automata, not storage: same propositions, same number
/// of states, and state by state the same acceptance and the same transition
/// function (the layout of the node store does not matter).
#[derive(Clone, Debug)]
pub struct Dfa {
    pub(crate) props: Vec<String>,
    /// Topologically ordered (children first); terminals are state numbers.
    pub(crate) nodes: Vec<Node>,
    pub(crate) roots: Vec<Ref>,
    pub(crate) accepting: Vec<bool>,
}

impl PartialEq for Dfa {
    fn eq(&self, other: &Dfa) -> bool {
        if self.props != other.props || self.accepting != other.accepting || self.nodes.len() != other.nodes.len() {
            return false;
        }
        // Both diagrams are reduced and ordered, so equal functions have
        // isomorphic diagrams: match nodes pairwise from the roots.
        let mut matched: Vec<u32> = vec![u32::MAX; self.nodes.len()];
        let mut stack: Vec<(Ref, Ref)> = self.roots.iter().copied().zip(other.roots.iter().copied()).collect();
        while let Some((a, b)) = stack.pop() {
            match (a.is_leaf(), b.is_leaf()) {
                (true, true) if a.payload() == b.payload() => {}
                (false, false) => {
                    let m = &mut matched[a.index()];
                    if *m == b.index() as u32 {
                        continue;
                    }
                    if *m != u32::MAX {
                        return false;
                    }
                    *m = b.index() as u32;
                    let (x, y) = (self.nodes[a.index()], other.nodes[b.index()]);
                    if x.var != y.var {
                        return false;
                    }
                    stack.push((x.lo, y.lo));
                    stack.push((x.hi, y.hi));
                }
                _ => return false,
            }
        }
        true
    }
}

impl Eq for Dfa {}

impl Dfa {
    /// An automaton from its parts (the caller guarantees the invariant).
    pub(crate) fn from_parts(props: Vec<String>, nodes: Vec<Node>, roots: Vec<Ref>, accepting: Vec<bool>) -> Dfa {
        Dfa { props, nodes, roots, accepting }
    }

    /// The propositions in diagram order; proposition `i` is bit `i` of a
    /// valuation.
    pub fn propositions(&self) -> &[String] {
        &self.props
    }

    /// The index of a proposition by name.
    pub fn prop_id(&self, name: &str) -> Option<PropId> {
        self.props.iter().position(|p| p == name).map(|i| PropId(i as u32))
    }

    /// The number of states.
    pub fn num_states(&self) -> usize {
        self.roots.len()
    }

    /// All states, in canonical order.
    pub fn states(&self) -> impl Iterator<Item = StateId> + '_ {
        (0..self.roots.len() as u32).map(StateId)
    }

    /// The initial state (always state 0).
    pub fn initial(&self) -> StateId {
        StateId(0)
    }

    /// Whether `s` is accepting.
    pub fn is_accepting(&self, s: StateId) -> bool {
        self.accepting[s.0 as usize]
    }

    /// The accepting states in increasing order.
    pub fn accepting_states(&self) -> Vec<StateId> {
        self.states().filter(|&s| self.is_accepting(s)).collect()
    }

    /// The number of shared decision-diagram nodes of all transitions.
    pub fn num_diagram_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// The successor of `s` on the valuation `letter` (bit `i` is
    /// proposition `i`; propositions from the 65th on read as false, use
    /// [`Dfa::step_with`] for those).
    pub fn step(&self, s: StateId, letter: u64) -> StateId {
        StateId(dd::eval(&self.nodes, self.roots[s.0 as usize], |v| bit(letter, v)))
    }

    /// The successor of `s` on the valuation given by `value`.
    pub fn step_with(&self, s: StateId, value: impl Fn(PropId) -> bool) -> StateId {
        StateId(dd::eval(&self.nodes, self.roots[s.0 as usize], |v| value(PropId(v))))
    }

    /// The state reached from the initial state on `word`.
    pub fn run(&self, word: &[u64]) -> StateId {
        word.iter().fold(self.initial(), |s, &l| self.step(s, l))
    }

    /// Whether `word` is accepted.
    pub fn accepts(&self, word: &[u64]) -> bool {
        self.is_accepting(self.run(word))
    }

    /// The outgoing edges of `s`, one per target, sorted by target; each
    /// guard is the disjoint cover of cubes given by the diagram's paths.
    pub fn edges(&self, s: StateId) -> Vec<Edge> {
        let mut by_target: Vec<(u32, Cube)> = Vec::new();
        let mut path: Vec<(PropId, bool)> = Vec::new();
        self.paths(self.roots[s.0 as usize], &mut path, &mut by_target);
        by_target.sort_by_key(|(t, _)| *t);
        let mut out: Vec<Edge> = Vec::new();
        for (t, cube) in by_target {
            match out.last_mut() {
                Some(e) if e.target.0 == t => e.guard.push(cube),
                _ => out.push(Edge { target: StateId(t), guard: vec![cube] }),
            }
        }
        out
    }

    fn paths(&self, r: Ref, path: &mut Vec<(PropId, bool)>, out: &mut Vec<(u32, Cube)>) {
        if r.is_leaf() {
            out.push((r.payload(), Cube { literals: path.clone() }));
            return;
        }
        let nd = self.nodes[r.index()];
        for (value, child) in [(false, nd.lo), (true, nd.hi)] {
            path.push((PropId(nd.var), value));
            self.paths(child, path, out);
            path.pop();
        }
    }

    /// The paths of `s`'s transition diagram under a partial valuation:
    /// where `fixed` gives a proposition a value only that branch is
    /// followed; each path is its target and the cube of the other
    /// propositions it tests. The cubes are pairwise disjoint and cover
    /// every valuation of the unfixed propositions, in the diagram's order
    /// (`false` branch first). Nothing is enumerated beyond the paths.
    pub fn paths_under(&self, s: StateId, fixed: impl Fn(PropId) -> Option<bool>) -> Vec<(StateId, Cube)> {
        let mut out = Vec::new();
        let mut path: Vec<(PropId, bool)> = Vec::new();
        // (node, path length before it, the literal that led to it).
        type Frame = (Ref, usize, Option<(PropId, bool)>);
        let mut stack: Vec<Frame> = vec![(self.roots[s.0 as usize], 0, None)];
        while let Some((r, depth, lit)) = stack.pop() {
            path.truncate(depth);
            if let Some(l) = lit {
                path.push(l);
            }
            if r.is_leaf() {
                out.push((StateId(r.payload()), Cube { literals: path.clone() }));
                continue;
            }
            let nd = self.nodes[r.index()];
            let var = PropId(nd.var);
            let d = path.len();
            match fixed(var) {
                Some(false) => stack.push((nd.lo, d, None)),
                Some(true) => stack.push((nd.hi, d, None)),
                None => {
                    stack.push((nd.hi, d, Some((var, true))));
                    stack.push((nd.lo, d, Some((var, false))));
                }
            }
        }
        out
    }

    /// The distinct successors of `s`, in increasing order.
    pub fn successors(&self, s: StateId) -> Vec<StateId> {
        self.successor_witnesses(s).into_iter().map(|(t, _)| t).collect()
    }

    /// The distinct successors of `s` in increasing order, each with one
    /// letter that leads there (don't-cares false). Visits each node of the
    /// state's diagram once, unlike [`Dfa::edges`], which lists every path.
    pub fn successor_witnesses(&self, s: StateId) -> Vec<(StateId, u64)> {
        let mut out: Vec<(StateId, u64)> = Vec::new();
        let mut visited: FxHashMap<Ref, ()> = FxHashMap::default();
        let mut stack = vec![(self.roots[s.0 as usize], 0u64)];
        while let Some((r, letter)) = stack.pop() {
            if r.is_leaf() {
                out.push((StateId(r.payload()), letter));
            } else if visited.insert(r, ()).is_none() {
                let nd = self.nodes[r.index()];
                let high = if nd.var < 64 { letter | 1 << nd.var } else { letter };
                stack.push((nd.hi, high));
                stack.push((nd.lo, letter));
            }
        }
        // The first letter found per target is the one kept.
        out.sort_by_key(|&(t, _)| t);
        out.dedup_by_key(|&mut (t, _)| t);
        out
    }

    /// The automaton of the complement language (same states).
    pub fn complement(&self) -> Dfa {
        let mut d = self.clone();
        d.accepting.iter_mut().for_each(|a| *a = !*a);
        d
    }

    /// The one-state automaton of the empty language (`accept` false) or of
    /// every word (`accept` true) over `props`.
    pub fn constant(props: Vec<String>, accept: bool) -> Dfa {
        Dfa { props, nodes: Vec::new(), roots: vec![Ref::leaf(0)], accepting: vec![accept] }
    }

    /// Whether the language is empty (minimality makes that one rejecting
    /// state).
    pub fn is_empty(&self) -> bool {
        self.roots.len() == 1 && !self.accepting[0]
    }

    /// Whether every word is accepted.
    pub fn is_universal(&self) -> bool {
        self.roots.len() == 1 && self.accepting[0]
    }

    /// A shortest accepted word (letters as bitmasks, don't-cares false), or
    /// `None` if the language is empty.
    pub fn shortest_accepted_word(&self) -> Option<Vec<u64>> {
        let n = self.num_states();
        let mut parent: Vec<Option<(u32, u64)>> = vec![None; n];
        let mut seen = vec![false; n];
        let mut queue = VecDeque::from([0u32]);
        seen[0] = true;
        while let Some(s) = queue.pop_front() {
            if self.accepting[s as usize] {
                let mut word = Vec::new();
                let mut cur = s;
                while let Some((p, letter)) = parent[cur as usize] {
                    word.push(letter);
                    cur = p;
                }
                word.reverse();
                return Some(word);
            }
            for (t, letter) in self.successor_witnesses(StateId(s)) {
                if !seen[t.0 as usize] {
                    seen[t.0 as usize] = true;
                    parent[t.0 as usize] = Some((s, letter));
                    queue.push_back(t.0);
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use crate::parse;

    /// Oracle: stepping letter by letter.
    #[test]
    fn paths_under_a_partial_valuation_partition_the_free_letters_by_target() {
        let f = parse("F (a && X b) && G !(c && d) && (a U (b || e))").unwrap();
        let dfa = super::Dfa::from_formula(&f).unwrap();
        let n = dfa.propositions().len() as u32;
        for s in dfa.states() {
            // Fix every subset of the propositions to every value.
            for fixed_mask in 0u64..1 << n {
                for fixed_val in (0u64..1 << n).filter(|v| v & !fixed_mask == 0) {
                    let paths =
                        dfa.paths_under(s, |p| (fixed_mask >> p.0 & 1 == 1).then_some(fixed_val >> p.0 & 1 == 1));
                    for letter in (0u64..1 << n).filter(|l| l & fixed_mask == fixed_val) {
                        let hits: Vec<_> = paths.iter().filter(|(_, c)| c.contains(letter)).collect();
                        assert_eq!(hits.len(), 1, "state {s:?}, letter {letter:b}: exactly one path");
                        assert_eq!(hits[0].0, dfa.step(s, letter));
                        assert!(hits[0].1.literals.iter().all(|(p, _)| fixed_mask >> p.0 & 1 == 0));
                    }
                }
            }
        }
    }
}
