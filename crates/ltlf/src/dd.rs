//! Shared multi-terminal decision diagrams (MTBDDs) over the propositions,
//! and the fast non-cryptographic hasher used by every hash-consing table.
//!
//! A diagram maps a valuation of the propositions to a terminal (a formula
//! during construction, a state afterwards). Nodes test one proposition each,
//! in the global proposition order, and are reduced (no node has equal
//! children) and hash-consed (no two nodes are equal), so a diagram is
//! canonical for its function and nodes are shared across all states.
//!
//! **Invariant:** a node's children always have smaller indices than the node
//! itself, so index order is a topological order (children first).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hasher in the style of rustc's FxHasher: fast on the small
/// integer keys used here. Only ever used for lookups, never to order output.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher {
    hash: u64,
}

const SEED: u64 = 0xf135_7aea_2e62_a9c5;

impl FxHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.hash = self.hash.wrapping_add(word).wrapping_mul(SEED);
    }
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut buf = [0u8; 8];
            buf[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(buf));
        }
    }
    #[inline]
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.hash.rotate_left(26)
    }
}

/// A strong 64-bit mixer (the SplitMix64 finaliser).
pub(crate) fn mix(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// A `HashMap` with [`FxHasher`].
pub(crate) type FxHashMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// A `HashSet` with [`FxHasher`].
pub(crate) type FxHashSet<K> = std::collections::HashSet<K, BuildHasherDefault<FxHasher>>;

/// A reference to a diagram node or a terminal.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct Ref(pub(crate) u32);

const LEAF_BIT: u32 = 1 << 31;

/// The largest number of nodes (or terminals) a diagram can address.
pub(crate) const MAX_INDEX: usize = (LEAF_BIT - 1) as usize;

impl Ref {
    #[inline]
    pub(crate) const fn leaf(payload: u32) -> Ref {
        debug_assert!(payload < LEAF_BIT);
        Ref(payload | LEAF_BIT)
    }
    #[inline]
    pub(crate) fn node(index: u32) -> Ref {
        debug_assert!(index < LEAF_BIT);
        Ref(index)
    }
    #[inline]
    pub(crate) fn is_leaf(self) -> bool {
        self.0 & LEAF_BIT != 0
    }
    /// The terminal payload (only meaningful for a leaf).
    #[inline]
    pub(crate) fn payload(self) -> u32 {
        self.0 & !LEAF_BIT
    }
    /// The node index (only meaningful for a node).
    #[inline]
    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}

/// One decision node: if proposition `var` holds go to `hi`, else to `lo`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Node {
    pub(crate) var: u32,
    pub(crate) lo: Ref,
    pub(crate) hi: Ref,
}

/// A store of reduced, hash-consed decision nodes.
#[derive(Default)]
pub(crate) struct Store {
    pub(crate) nodes: Vec<Node>,
    unique: FxHashMap<Node, u32>,
}

impl Store {
    pub(crate) fn with_capacity(n: usize) -> Store {
        let mut h = FxHashMap::default();
        h.reserve(n);
        Store { nodes: Vec::with_capacity(n), unique: h }
    }

    /// The node testing `var` with the given children, reduced and shared.
    #[inline]
    pub(crate) fn mk(&mut self, var: u32, lo: Ref, hi: Ref) -> Ref {
        if lo == hi {
            return lo;
        }
        let key = Node { var, lo, hi };
        let next = self.nodes.len() as u32;
        let idx = *self.unique.entry(key).or_insert(next);
        if idx == next {
            self.nodes.push(key);
        }
        Ref::node(idx)
    }

    /// The variable tested at `r`, or `u32::MAX` for a terminal.
    #[inline]
    pub(crate) fn var(&self, r: Ref) -> u32 {
        if r.is_leaf() { u32::MAX } else { self.nodes[r.index()].var }
    }

    /// The two cofactors of `r` with respect to `var` (which must not be
    /// below `r`'s own variable).
    #[inline]
    pub(crate) fn cofactors(&self, r: Ref, var: u32) -> (Ref, Ref) {
        if r.is_leaf() {
            return (r, r);
        }
        let n = self.nodes[r.index()];
        if n.var == var { (n.lo, n.hi) } else { (r, r) }
    }

    /// The topmost variable of three diagrams, with their cofactors by it:
    /// `(var, [a0, b0, c0], [a1, b1, c1])`. One Shannon-expansion step of a
    /// ternary operation.
    #[inline]
    pub(crate) fn split3(&self, a: Ref, b: Ref, c: Ref) -> (u32, [Ref; 3], [Ref; 3]) {
        let var = self.var(a).min(self.var(b)).min(self.var(c));
        let (a0, a1) = self.cofactors(a, var);
        let (b0, b1) = self.cofactors(b, var);
        let (c0, c1) = self.cofactors(c, var);
        (var, [a0, b0, c0], [a1, b1, c1])
    }

    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }
}

/// Follows `r` under a valuation given as a predicate on variables.
#[inline]
pub(crate) fn eval(nodes: &[Node], mut r: Ref, value: impl Fn(u32) -> bool) -> u32 {
    while !r.is_leaf() {
        let n = nodes[r.index()];
        r = if value(n.var) { n.hi } else { n.lo };
    }
    r.payload()
}

/// A lossy, direct-mapped memo table for ternary diagram operations (the
/// "computed table" of BDD packages): one probe per lookup, newer entries
/// overwrite older ones. Losing an entry only costs a recomputation; results
/// stay canonical because nodes are hash-consed in a [`Store`].
pub(crate) struct Cache {
    slots: Vec<[u32; 4]>,
    mask: usize,
}

const EMPTY_SLOT: [u32; 4] = [u32::MAX; 4];

impl Cache {
    pub(crate) fn new() -> Cache {
        Cache { slots: vec![EMPTY_SLOT; 1 << 6], mask: (1 << 6) - 1 }
    }

    #[inline]
    fn slot(&self, a: Ref, b: Ref, c: Ref) -> usize {
        let mut h = FxHasher::default();
        h.write_u64(u64::from(a.0) << 32 | u64::from(b.0));
        h.write_u32(c.0);
        (h.finish() as usize) & self.mask
    }

    #[inline]
    pub(crate) fn get(&self, a: Ref, b: Ref, c: Ref) -> Option<Ref> {
        let s = self.slots[self.slot(a, b, c)];
        (s[0] == a.0 && s[1] == b.0 && s[2] == c.0).then_some(Ref(s[3]))
    }

    #[inline]
    pub(crate) fn put(&mut self, a: Ref, b: Ref, c: Ref, r: Ref) {
        let i = self.slot(a, b, c);
        self.slots[i] = [a.0, b.0, c.0, r.0];
    }

    /// Grows the table (dropping its contents) so that it keeps at least
    /// `live` slots, a quarter of a GiB at most.
    pub(crate) fn fit(&mut self, live: usize) {
        const MAX_SLOTS: usize = 1 << 24;
        if live > self.slots.len() && self.slots.len() < MAX_SLOTS {
            let size = live.next_power_of_two().min(MAX_SLOTS);
            self.slots = vec![EMPTY_SLOT; size];
            self.mask = size - 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mk_reduces_and_shares() {
        let mut s = Store::default();
        let a = Ref::leaf(0);
        let b = Ref::leaf(1);
        assert_eq!(s.mk(0, a, a), a);
        let n1 = s.mk(3, a, b);
        let n2 = s.mk(3, a, b);
        assert_eq!(n1, n2);
        assert_eq!(s.len(), 1);
        assert_eq!(eval(&s.nodes, n1, |v| v == 3), 1);
        assert_eq!(eval(&s.nodes, n1, |_| false), 0);
    }
}
