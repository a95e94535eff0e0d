//! Minimisation: Moore partition refinement over the shared diagram (hashed
//! rounds first, exact rounds from their partition), and the quotient in
//! canonical numbering.

use crate::dd::{FxHashMap, Node, Ref, Store, mix};
use crate::dfa::Dfa;

/// A complete DFA with symbolic transitions, not necessarily minimal.
pub(crate) struct Raw {
    /// Topologically ordered (children first); terminals are state indices.
    pub(crate) nodes: Vec<Node>,
    pub(crate) roots: Vec<Ref>,
    pub(crate) accepting: Vec<bool>,
    pub(crate) initial: u32,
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
    pub(crate) fn minimize(self, props: Vec<String>) -> (Dfa, usize) {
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
        Dfa::from_parts(props, nodes, roots, accepting)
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
            return Dfa::from_parts(props, nodes, roots, accepting);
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
        Dfa::from_parts(props, nodes, roots, accepting)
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
