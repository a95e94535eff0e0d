//! The minimal complete DFA of an LTLf formula: construction, minimisation,
//! queries, products, and DOT/JSON export.
//!
//! Transitions are symbolic: each state has the root of a decision diagram
//! over the propositions whose terminals are states, and all states share one
//! node store. Nothing enumerates the `2^|AP|` letters.
//!
//! **Invariant:** a [`Dfa`] is minimal and complete, its states are numbered
//! in a canonical order (breadth-first from the initial state, successors in
//! the order a depth-first walk of the shared diagram meets them, `false`
//! branch first), and its diagram is reduced and shared. Two equivalent formulas built with the same proposition order
//! therefore give equal `Dfa`s (and byte-identical exports).

use std::collections::VecDeque;
use std::fmt::Write as _;

use serde::Serialize;

use crate::compose::Composer;
use crate::dd::{self, FxHashMap, Node, Ref, Store};
use crate::order::default_order;
use crate::progress::{MAX_ATOMS, Progression, ReadError, decode, encode};
use crate::syntax::Formula;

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

/// Why a DFA could not be built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DfaError {
    /// An explicit proposition order lacks a proposition of the formula.
    #[error("proposition '{0}' of the formula is missing from the proposition order")]
    MissingProposition(String),
    /// An explicit proposition order names a proposition twice.
    #[error("proposition '{0}' appears twice in the proposition order")]
    DuplicateProposition(String),
    /// The construction exceeded its node or state budget.
    #[error("automaton too large: more than {limit} decision-diagram nodes or states (raise the limit)")]
    TooLarge {
        /// The limit that was exceeded.
        limit: usize,
    },
    /// The formula has more temporal sub-formulas than the construction handles.
    #[error("formula has more than {limit} distinct temporal sub-formulas and propositions")]
    TooManyAtoms {
        /// The atom limit.
        limit: usize,
    },
    /// The formula nests too deeply to be processed safely.
    #[error("formula nested more than {limit} levels deep")]
    TooDeep {
        /// The depth limit.
        limit: usize,
    },
    /// Two automata combined in a product have different proposition orders.
    #[error("the automata have different proposition orders: {0:?} and {1:?}")]
    PropositionMismatch(Vec<String>, Vec<String>),
}

/// How two languages are combined by [`Dfa::product`].
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum BoolOp {
    /// Intersection.
    And,
    /// Union.
    Or,
    /// Symmetric difference (empty iff the languages are equal).
    Xor,
    /// `L1 -> L2`: words in `L2` or not in `L1` (universal iff `L1 ⊆ L2`).
    Implies,
}

impl BoolOp {
    fn eval(self, a: bool, b: bool) -> bool {
        match self {
            BoolOp::And => a && b,
            BoolOp::Or => a || b,
            BoolOp::Xor => a != b,
            BoolOp::Implies => !a || b,
        }
    }
}

/// The largest formula depth the construction accepts (its passes recurse
/// over the formula). The parser's own limit is lower.
pub const MAX_FORMULA_DEPTH: usize = 4 * crate::parse::MAX_DEPTH;

/// See [`DfaBuilder::split_threshold`]: measured on the benchmark families,
/// halving pays off from about 12 independent groups.
const DEFAULT_SPLIT_THRESHOLD: usize = 12;

/// Options for building a [`Dfa`].
#[derive(Clone, Debug)]
pub struct DfaBuilder {
    order: Option<Vec<String>>,
    pub(crate) max_nodes: usize,
    pub(crate) compositional: bool,
    pub(crate) split_threshold: usize,
    pub(crate) decompose_above: usize,
}

impl Default for DfaBuilder {
    fn default() -> Self {
        DfaBuilder {
            order: None,
            max_nodes: 1 << 26,
            compositional: true,
            split_threshold: DEFAULT_SPLIT_THRESHOLD,
            decompose_above: crate::compose::HEAVY,
        }
    }
}

/// Counters from one construction.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct BuildStats {
    /// Temporal atoms of the formula (literals, `X`, `U`), the variables of
    /// the state BDDs.
    pub atoms: usize,
    /// Nodes of the state BDDs (states and their sub-functions).
    pub state_bdd_nodes: usize,
    /// States of the progression automaton before minimisation.
    pub unminimised_states: usize,
    /// Decision-diagram nodes created during construction.
    pub construction_nodes: usize,
    /// Refinement rounds of the minimisation (the most of any component).
    pub refinement_rounds: usize,
    /// Parts built directly and combined by products (1 when the formula
    /// was built directly as a whole). The counters above are sums over the
    /// parts' direct constructions.
    pub components: usize,
    /// Products taken to combine the parts (each one minimised).
    pub products: usize,
    /// The most state pairs one product reached before its minimisation.
    pub largest_product: usize,
    /// Time spent in direct constructions, in microseconds (0 where the
    /// platform has no clock).
    pub direct_us: u64,
    /// Time spent in products, in microseconds.
    pub product_us: u64,
}

impl DfaBuilder {
    /// Default options: heuristic proposition order, 2^26 nodes at most.
    pub fn new() -> DfaBuilder {
        DfaBuilder::default()
    }

    /// Use exactly this proposition order (it may name propositions that the
    /// formula does not use; they become don't-cares).
    pub fn proposition_order(mut self, order: Vec<String>) -> DfaBuilder {
        self.order = Some(order);
        self
    }

    /// Give up with [`DfaError::TooLarge`] beyond this many diagram nodes or
    /// states.
    pub fn max_nodes(mut self, limit: usize) -> DfaBuilder {
        self.max_nodes = limit.min(dd::MAX_INDEX);
        self
    }

    /// Builds the minimal complete DFA of `f`.
    pub fn build(&self, f: &Formula) -> Result<Dfa, DfaError> {
        self.build_with_stats(f).map(|(d, _)| d)
    }

    /// Whether the construction may take the formula apart (default: yes).
    /// With it, a conjunction of many independent groups of conjuncts
    /// (groups with disjoint propositions) is halved while it has at least
    /// [`DfaBuilder::split_threshold`] groups, and a group whose atoms
    /// interact too much for the direct construction is taken apart at its
    /// Boolean structure; the parts' minimal DFAs are combined by minimised
    /// products. Without it, the whole formula is built by derivatives. The
    /// result is the same either way; only the time differs.
    pub fn compositional(mut self, on: bool) -> DfaBuilder {
        self.compositional = on;
        self
    }

    /// The fewest independent groups worth splitting (default 12, at
    /// least 2). Below it the direct construction is faster.
    pub fn split_threshold(mut self, groups: usize) -> DfaBuilder {
        self.split_threshold = groups.max(2);
        self
    }

    /// The weight above which a group of conjuncts that share propositions
    /// is taken apart rather than built directly (default 24). The weight
    /// is the number of distinct propositions and temporal sub-formulas, the
    /// atoms the direct construction would use. 0 takes every Boolean
    /// connective apart; `usize::MAX` never does. The result is the same.
    pub fn decompose_above(mut self, atoms: usize) -> DfaBuilder {
        self.decompose_above = atoms;
        self
    }

    /// Builds the minimal complete DFA of `f` and reports counters.
    pub fn build_with_stats(&self, f: &Formula) -> Result<(Dfa, BuildStats), DfaError> {
        if f.depth() > MAX_FORMULA_DEPTH {
            return Err(DfaError::TooDeep { limit: MAX_FORMULA_DEPTH });
        }
        let props = match &self.order {
            Some(order) => {
                let mut seen = FxHashMap::default();
                for p in order {
                    if seen.insert(p.as_str(), ()).is_some() {
                        return Err(DfaError::DuplicateProposition(p.clone()));
                    }
                }
                if let Some(p) = f.propositions().into_iter().find(|p| !seen.contains_key(p.as_str())) {
                    return Err(DfaError::MissingProposition(p));
                }
                order.clone()
            }
            None => default_order(f),
        };
        let mut composer = Composer::new(self, &props);
        let dfa = composer.build(f)?;
        Ok((dfa, composer.stats))
    }

    /// The direct construction: derivatives of canonical states, then
    /// minimisation.
    pub(crate) fn build_direct(&self, f: &Formula, props: Vec<String>) -> Result<(Dfa, BuildStats), DfaError> {
        let vars: FxHashMap<String, u32> = props.iter().enumerate().map(|(i, p)| (p.clone(), i as u32)).collect();
        let mut pg = Progression::new();
        let init = pg.read(f, &vars, &mut FxHashMap::default()).map_err(|e| match e {
            ReadError::TooManyAtoms => DfaError::TooManyAtoms { limit: MAX_ATOMS },
        })?;

        // Breadth-first over the reachable states. A state is a state BDD;
        // terminals of the derivative diagrams are encoded state BDDs.
        let mut states: Vec<Ref> = vec![init];
        // Terminal payload (encoded state BDD) -> state number.
        const NONE: u32 = u32::MAX;
        let mut index: Vec<u32> = vec![NONE; pg.states.len() + 2];
        index[encode(init).payload() as usize] = 0;
        let mut roots = Vec::new();
        let mut seen_node: Vec<bool> = Vec::new();
        let mut stack = Vec::new();
        let mut i = 0;
        while i < states.len() {
            let root = pg.delta(states[i]);
            roots.push(root);
            if pg.letters.len() > self.max_nodes || pg.states.len() > self.max_nodes {
                return Err(DfaError::TooLarge { limit: self.max_nodes });
            }
            seen_node.resize(pg.letters.len(), false);
            stack.push(root);
            while let Some(r) = stack.pop() {
                if r.is_leaf() {
                    let p = r.payload() as usize;
                    if p >= index.len() {
                        index.resize(pg.states.len() + 2, NONE);
                    }
                    if index[p] == NONE {
                        index[p] = states.len() as u32;
                        states.push(decode(r.payload()));
                    }
                } else if !seen_node[r.index()] {
                    seen_node[r.index()] = true;
                    let n = pg.letters.nodes[r.index()];
                    stack.push(n.hi);
                    stack.push(n.lo);
                }
            }
            i += 1;
        }

        // Compact the reachable part, terminals renamed to state indices.
        let mut compact: Vec<Ref> = vec![Ref::leaf(0); pg.letters.len()];
        let mut nodes: Vec<Node> = Vec::new();
        let rename = |r: Ref, compact: &[Ref]| {
            if r.is_leaf() { Ref::leaf(index[r.payload() as usize]) } else { compact[r.index()] }
        };
        for (k, n) in pg.letters.nodes.iter().enumerate() {
            if seen_node[k] {
                compact[k] = Ref::node(nodes.len() as u32);
                nodes.push(Node { var: n.var, lo: rename(n.lo, &compact), hi: rename(n.hi, &compact) });
            }
        }
        let raw = Raw {
            roots: roots.iter().map(|&r| rename(r, &compact)).collect(),
            accepting: states.iter().map(|&s| pg.accepts_empty(s)).collect(),
            nodes,
            initial: 0,
        };
        let mut stats = BuildStats {
            atoms: pg.num_atoms(),
            state_bdd_nodes: pg.states.len(),
            unminimised_states: states.len(),
            construction_nodes: pg.letters.len(),
            refinement_rounds: 0,
            components: 1,
            ..BuildStats::default()
        };
        drop(pg);
        let (dfa, rounds) = raw.minimize(props);
        stats.refinement_rounds = rounds;
        Ok((dfa, stats))
    }
}

/// A complete DFA with symbolic transitions, not necessarily minimal.
struct Raw {
    /// Topologically ordered (children first); terminals are state indices.
    nodes: Vec<Node>,
    roots: Vec<Ref>,
    accepting: Vec<bool>,
    initial: u32,
}

impl Raw {
    /// Moore partition refinement over the shared diagram, then the canonical
    /// quotient. Returns the DFA and the number of refinement rounds.
    ///
    /// Each round gives every node a signature: the node's function with
    /// terminals replaced by the current classes, hash-consed as a reduced
    /// diagram (so equal functions get equal signatures). A state's new class
    /// is its old class with the signature of its root. The partition is
    /// stable when a round creates no new class.
    fn minimize(self, props: Vec<String>) -> (Dfa, usize) {
        let n = self.roots.len();
        // Hashed rounds first: cheap, and usually they prove the automaton
        // minimal, or leave one exact round to confirm their partition.
        let (mut class, hashed_count, mut rounds) = self.hashed_partition();
        if hashed_count == n {
            return (self.quotient(&class, n, props), rounds);
        }
        let mut count = hashed_count as u32;
        let mut sig: Vec<Ref> = vec![Ref::leaf(0); self.nodes.len()];
        let mut table: FxHashMap<(u32, Ref, Ref), u32> = FxHashMap::default();
        table.reserve(self.nodes.len());
        let mut classes: FxHashMap<(u32, Ref), u32> = FxHashMap::default();
        classes.reserve(n);
        let mut next_class = vec![0u32; n];
        // The signature diagram of the current round, in creation order
        // (children first).
        let mut sig_nodes: Vec<Node> = Vec::new();
        loop {
            rounds += 1;
            table.clear();
            sig_nodes.clear();
            let map = |r: Ref, sig: &[Ref], class: &[u32]| {
                if r.is_leaf() { Ref::leaf(class[r.payload() as usize]) } else { sig[r.index()] }
            };
            for k in 0..self.nodes.len() {
                let nd = self.nodes[k];
                let lo = map(nd.lo, &sig, &class);
                let hi = map(nd.hi, &sig, &class);
                sig[k] = if lo == hi {
                    lo
                } else {
                    let fresh = table.len() as u32;
                    let id = *table.entry((nd.var, lo, hi)).or_insert(fresh);
                    if id == fresh {
                        sig_nodes.push(Node { var: nd.var, lo, hi });
                    }
                    Ref::node(id)
                };
            }
            classes.clear();
            for s in 0..n {
                let key = (class[s], map(self.roots[s], &sig, &class));
                let fresh = classes.len() as u32;
                next_class[s] = *classes.entry(key).or_insert(fresh);
            }
            let new_count = classes.len() as u32;
            if new_count == count {
                // Nothing split: this round's signatures, over the classes
                // it started from, are the quotient's diagram.
                let roots: Vec<Ref> = self.roots.iter().map(|&r| map(r, &sig, &class)).collect();
                return (self.quotient_by_signatures(&class, count as usize, &roots, sig_nodes, props), rounds);
            }
            std::mem::swap(&mut class, &mut next_class);
            count = new_count;
            // A discrete partition cannot split further.
            if new_count as usize == n {
                break;
            }
        }
        (self.quotient(&class, count as usize, props), rounds)
    }

    /// The quotient by the stable partition `class` from the signature
    /// diagram of its last refinement round: `nodes` (reduced, distinct,
    /// children first; terminals are classes) and each state's root in it,
    /// equal within a class. Renaming the terminals bijectively to the
    /// canonical numbering (see `canonical_order`) keeps the diagram
    /// reduced and distinct, so no second hash-consing pass is needed.
    fn quotient_by_signatures(
        &self,
        class: &[u32],
        count: usize,
        roots: &[Ref],
        mut nodes: Vec<Node>,
        props: Vec<String>,
    ) -> Dfa {
        let rep = representatives(class, count);
        let start = class[self.initial as usize];
        let (number, order, visited) =
            canonical_order(&nodes, start, count, |c| roots[rep[c as usize] as usize], |t| t);
        // Every signature node is the image of a node under some state's
        // root, so the walk met them all.
        debug_assert!(visited.iter().all(|&v| v), "unreachable signature nodes");
        let rename = |r: Ref| if r.is_leaf() { Ref::leaf(number[r.payload() as usize]) } else { r };
        for nd in &mut nodes {
            nd.lo = rename(nd.lo);
            nd.hi = rename(nd.hi);
        }
        let roots = order.iter().map(|&c| rename(roots[rep[c as usize] as usize])).collect();
        let accepting = order.iter().map(|&c| self.accepting[rep[c as usize] as usize]).collect();
        Dfa { props, nodes, roots, accepting }
    }

    /// Moore refinement on 64-bit hashes instead of hash-consed
    /// signatures: each round gives every node a hash of its *function* with
    /// terminals replaced by their state's current hash (reduced: a node
    /// whose children hash equal takes their hash), and every state the hash
    /// of its old hash and its root's; rounds go on while they split. Equal
    /// functions always hash equal, so equivalent states always share a hash
    /// and the partition by `(accepting, hash)` is never finer than the
    /// minimal automaton's; distinct hashes prove distinct states, so a
    /// discrete result is final. A collision can only make the partition
    /// coarser, which the exact refinement that starts from it repairs.
    /// Returns the classes (numbered by first state), their count, and the
    /// rounds taken.
    fn hashed_partition(&self) -> (Vec<u32>, usize, usize) {
        let n = self.roots.len();
        let mut state: Vec<u64> = (0..n).map(|s| mix(u64::from(self.accepting[s]) ^ 0x9e37_79b9_7f4a_7c15)).collect();
        let mut next: Vec<u64> = vec![0; n];
        let mut h: Vec<u64> = vec![0; self.nodes.len()];
        let mut ids: FxHashMap<(bool, u64), u32> = FxHashMap::default();
        ids.reserve(n);
        let mut class = vec![0u32; n];
        let mut count =
            usize::from(self.accepting.iter().any(|&a| a)) + usize::from(self.accepting.iter().any(|&a| !a));
        let mut rounds = 0;
        loop {
            rounds += 1;
            let get =
                |r: Ref, h: &[u64], state: &[u64]| if r.is_leaf() { state[r.payload() as usize] } else { h[r.index()] };
            for k in 0..self.nodes.len() {
                let nd = self.nodes[k];
                let (lo, hi) = (get(nd.lo, &h, &state), get(nd.hi, &h, &state));
                h[k] = if lo == hi { lo } else { mix(mix(mix(u64::from(nd.var) + 1) ^ lo).wrapping_add(hi)) };
            }
            ids.clear();
            for s in 0..n {
                next[s] = mix(state[s].rotate_left(29) ^ get(self.roots[s], &h, &state));
                let fresh = ids.len() as u32;
                class[s] = *ids.entry((self.accepting[s], next[s])).or_insert(fresh);
            }
            std::mem::swap(&mut state, &mut next);
            let new_count = ids.len();
            let settled = new_count == count || new_count == n;
            count = new_count;
            if settled {
                return (class, count, rounds);
            }
        }
    }

    /// The quotient by a congruence `class`, with canonical numbering.
    fn quotient(&self, class: &[u32], count: usize, props: Vec<String>) -> Dfa {
        let rep = representatives(class, count);
        let start = class[self.initial as usize];
        let (number, order, _) =
            canonical_order(&self.nodes, start, count, |c| self.roots[rep[c as usize] as usize], |s| class[s as usize]);
        let term = |r: Ref| Ref::leaf(number[class[r.payload() as usize] as usize]);
        // With a discrete partition no two nodes can merge: keep the nodes
        // (already reduced, distinct and topologically ordered) and rename
        // their terminals. Otherwise rebuild with hash-consing.
        if count == class.len() {
            let rename = |r: Ref| if r.is_leaf() { term(r) } else { r };
            let nodes = self.nodes.iter().map(|n| Node { var: n.var, lo: rename(n.lo), hi: rename(n.hi) }).collect();
            let roots = order.iter().map(|&c| rename(self.roots[rep[c as usize] as usize])).collect();
            let accepting = order.iter().map(|&c| self.accepting[rep[c as usize] as usize]).collect();
            return Dfa { props, nodes, roots, accepting };
        }
        let mut store = Store::with_capacity(self.nodes.len());
        let mut image: Vec<Ref> = vec![Ref::leaf(0); self.nodes.len()];
        let mut done = vec![false; self.nodes.len()];
        let mut roots = Vec::with_capacity(order.len());
        let mut stack = Vec::new();
        for &c in &order {
            let r = self.roots[rep[c as usize] as usize];
            if r.is_leaf() {
                roots.push(term(r));
                continue;
            }
            stack.push((r, false));
            while let Some((x, expanded)) = stack.pop() {
                if x.is_leaf() || done[x.index()] {
                    continue;
                }
                let nd = self.nodes[x.index()];
                if expanded {
                    let get = |c: Ref, image: &[Ref]| if c.is_leaf() { term(c) } else { image[c.index()] };
                    let (lo, hi) = (get(nd.lo, &image), get(nd.hi, &image));
                    image[x.index()] = store.mk(nd.var, lo, hi);
                    done[x.index()] = true;
                } else {
                    stack.push((x, true));
                    stack.push((nd.hi, false));
                    stack.push((nd.lo, false));
                }
            }
            roots.push(image[r.index()]);
        }
        let nodes = store.nodes;
        let accepting = order.iter().map(|&c| self.accepting[rep[c as usize] as usize]).collect();
        Dfa { props, nodes, roots, accepting }
    }
}

/// The first state of each of `count` classes.
fn representatives(class: &[u32], count: usize) -> Vec<u32> {
    let mut rep = vec![u32::MAX; count];
    for (s, &c) in class.iter().enumerate() {
        if rep[c as usize] == u32::MAX {
            rep[c as usize] = s as u32;
        }
    }
    rep
}

/// The canonical numbering of `count` classes over the diagram `nodes`:
/// breadth-first from class `start`; a class's successors are numbered in
/// the order a depth-first walk of its diagram (`root` of the class, false
/// branch first) meets them, skipping nodes that an earlier walk already
/// explored. That order depends only on the (canonical) shared diagram, and
/// the walk is linear in its size. `leaf_class` maps a terminal's payload to
/// its class. Returns each class's number, the classes in that order, and
/// which nodes the walks met.
fn canonical_order(
    nodes: &[Node],
    start: u32,
    count: usize,
    root: impl Fn(u32) -> Ref,
    leaf_class: impl Fn(u32) -> u32,
) -> (Vec<u32>, Vec<u32>, Vec<bool>) {
    let mut number = vec![u32::MAX; count];
    let mut order: Vec<u32> = Vec::with_capacity(count);
    number[start as usize] = 0;
    order.push(start);
    let mut head = 0;
    let mut stack = Vec::new();
    let mut visited = vec![false; nodes.len()];
    while head < order.len() {
        stack.push(root(order[head]));
        while let Some(r) = stack.pop() {
            if r.is_leaf() {
                let t = leaf_class(r.payload());
                if number[t as usize] == u32::MAX {
                    number[t as usize] = order.len() as u32;
                    order.push(t);
                }
            } else if !visited[r.index()] {
                visited[r.index()] = true;
                let nd = nodes[r.index()];
                stack.push(nd.hi);
                stack.push(nd.lo);
            }
        }
        head += 1;
    }
    (number, order, visited)
}

/// The states of a product as they are met: their pairs, in order, and the
/// number of each pair.
struct PairStates {
    index: PairIndex,
    pairs: Vec<(u32, u32)>,
    num_b: u32,
}

impl PairStates {
    /// The number of the pair `(a, b)`, a fresh one when it is new.
    fn number(&mut self, a: u32, b: u32) -> u32 {
        let key = a * self.num_b + b;
        match self.index.get(key) {
            Some(s) => s,
            None => {
                let s = self.pairs.len() as u32;
                self.index.insert(key, s);
                self.pairs.push((a, b));
                s
            }
        }
    }
}

/// Product state numbers by pair key `a * |other| + b`: a flat table while
/// the key space is small, a hash map beyond.
enum PairIndex {
    Dense(Vec<u32>),
    Sparse(FxHashMap<u32, u32>),
}

impl PairIndex {
    /// Key spaces up to this size get a flat table (4 MiB).
    const DENSE_MAX: usize = 1 << 20;

    fn new(keys: usize) -> PairIndex {
        if keys <= Self::DENSE_MAX {
            PairIndex::Dense(vec![u32::MAX; keys])
        } else {
            PairIndex::Sparse(FxHashMap::default())
        }
    }

    fn get(&self, key: u32) -> Option<u32> {
        match self {
            PairIndex::Dense(v) => v.get(key as usize).copied().filter(|&s| s != u32::MAX),
            PairIndex::Sparse(m) => m.get(&key).copied(),
        }
    }

    fn insert(&mut self, key: u32, state: u32) {
        match self {
            PairIndex::Dense(v) => v[key as usize] = state,
            PairIndex::Sparse(m) => {
                m.insert(key, state);
            }
        }
    }
}

/// A strong 64-bit mixer (the SplitMix64 finaliser).
pub(crate) fn mix(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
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
    props: Vec<String>,
    /// Topologically ordered (children first); terminals are state numbers.
    nodes: Vec<Node>,
    roots: Vec<Ref>,
    accepting: Vec<bool>,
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
    /// The minimal DFA of `f` with default options (see [`DfaBuilder`]).
    pub fn from_formula(f: &Formula) -> Result<Dfa, DfaError> {
        DfaBuilder::new().build(f)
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

    /// The minimal DFA of the combination of both languages. Both automata
    /// must have the same proposition order.
    pub fn product(&self, other: &Dfa, op: BoolOp) -> Result<Dfa, DfaError> {
        self.product_counted(other, op).map(|(d, _)| d)
    }

    /// [`Dfa::product`], also returning the number of reachable state pairs
    /// before minimisation.
    pub(crate) fn product_counted(&self, other: &Dfa, op: BoolOp) -> Result<(Dfa, usize), DfaError> {
        if self.props != other.props {
            return Err(DfaError::PropositionMismatch(self.props.clone(), other.props.clone()));
        }
        // Pairs are packed into one terminal payload.
        if self.num_states().saturating_mul(other.num_states()) > dd::MAX_INDEX {
            return Err(DfaError::TooLarge { limit: dd::MAX_INDEX });
        }
        // Product states are numbered as their pair is first met; the
        // diagram's terminals are those numbers.
        let mut states = PairStates {
            index: PairIndex::new(self.num_states() * other.num_states()),
            pairs: Vec::new(),
            num_b: other.num_states() as u32,
        };
        states.number(0, 0);
        let mut store = Store::with_capacity(self.nodes.len() + other.nodes.len());
        let mut memo: FxHashMap<u64, Ref> = FxHashMap::default();
        memo.reserve(4 * (self.nodes.len() + other.nodes.len()));
        let mut roots = Vec::new();
        let mut i = 0;
        while i < states.pairs.len() {
            let (a, b) = states.pairs[i];
            let (ra, rb) = (self.roots[a as usize], other.roots[b as usize]);
            roots.push(self.pair_apply(other, ra, rb, &mut store, &mut memo, &mut states));
            i += 1;
        }
        let pairs = states.pairs;
        let nodes = store.nodes;
        let raw = Raw {
            roots,
            accepting: pairs
                .iter()
                .map(|&(a, b)| op.eval(self.accepting[a as usize], other.accepting[b as usize]))
                .collect(),
            nodes,
            initial: 0,
        };
        let pairs = raw.roots.len();
        Ok((raw.minimize(self.props.clone()).0, pairs))
    }

    fn pair_apply(
        &self,
        other: &Dfa,
        a: Ref,
        b: Ref,
        store: &mut Store,
        memo: &mut FxHashMap<u64, Ref>,
        states: &mut PairStates,
    ) -> Ref {
        if a.is_leaf() && b.is_leaf() {
            return Ref::leaf(states.number(a.payload(), b.payload()));
        }
        // The third key component is unused by this binary operation.
        let key = u64::from(a.0) << 32 | u64::from(b.0);
        if let Some(&r) = memo.get(&key) {
            return r;
        }
        let va = if a.is_leaf() { u32::MAX } else { self.nodes[a.index()].var };
        let vb = if b.is_leaf() { u32::MAX } else { other.nodes[b.index()].var };
        let var = va.min(vb);
        let (a0, a1) = if va == var { (self.nodes[a.index()].lo, self.nodes[a.index()].hi) } else { (a, a) };
        let (b0, b1) = if vb == var { (other.nodes[b.index()].lo, other.nodes[b.index()].hi) } else { (b, b) };
        let lo = self.pair_apply(other, a0, b0, store, memo, states);
        let hi = self.pair_apply(other, a1, b1, store, memo, states);
        let r = store.mk(var, lo, hi);
        memo.insert(key, r);
        r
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

    /// `None` if both automata accept the same language, otherwise a
    /// shortest word accepted by exactly one of them.
    pub fn difference_witness(&self, other: &Dfa) -> Result<Option<Vec<u64>>, DfaError> {
        Ok(self.product(other, BoolOp::Xor)?.shortest_accepted_word())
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
