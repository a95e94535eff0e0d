//! Products of two automata over the same propositions, minimised, and the
//! language comparison built on them.

use crate::dd::{self, FxHashMap, Ref, Store};
use crate::dfa::Dfa;
use crate::error::DfaError;
use crate::minimize::Raw;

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

impl Dfa {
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

    /// `None` if both automata accept the same language, otherwise a
    /// shortest word accepted by exactly one of them.
    pub fn difference_witness(&self, other: &Dfa) -> Result<Option<Vec<u64>>, DfaError> {
        Ok(self.product(other, BoolOp::Xor)?.shortest_accepted_word())
    }
}
