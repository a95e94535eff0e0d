//! The compositional route of the DFA construction: which parts of a formula
//! are built directly (derivatives, then minimisation) and how the parts'
//! minimal DFAs are combined by products.
//!
//! The direct construction is fastest when every group of conjuncts that
//! share propositions is small: its cost follows the size of the result. It
//! is slow when many temporal atoms interact, as in the long conjunctions of
//! `G(!X g_i || r_i)` and mutual-exclusion clauses of arbiter
//! specifications, where state BDDs over all atoms grow huge for a tiny
//! automaton. So the cost estimate is the **weight** of a group: its
//! distinct propositions and temporal sub-formulas, the atoms that the direct
//! construction would use. A formula whose every dependent group weighs at
//! most [`HEAVY`] atoms (by default; see [`crate::DfaBuilder::decompose_above`]) is
//! built directly; a heavier one is taken apart at its
//! Boolean structure (`&&`, `||`, `!`, `->`, `<->`, and `G` over `&&`, `F`
//! over `||`), each part built the same way, and the parts' minimal DFAs
//! combined by products, the two smallest first, each product minimised.
//! A conjunction with an empty part or a disjunction with a universal part
//! stops there, and so does an implication with an empty antecedent; an
//! implication with a small antecedent is distributed over the conjuncts of
//! its consequent, so that guarantees which hold under the assumption one
//! by one drop out without their product ever being built.
//!
//! Every route gives the same minimal DFA with the same canonical numbering
//! (see [`Dfa`]'s invariant); the route only decides the time.

use std::hash::{Hash, Hasher};

use crate::dd::mix;
use crate::dd::{FxHashMap, FxHashSet, FxHasher};
use crate::dfa::Dfa;
use crate::direct;
use crate::error::DfaError;
use crate::product::BoolOp;
use crate::stats::BuildStats;
use crate::syntax::Formula;
use crate::union_find::UnionFind;

/// The default of [`crate::DfaBuilder::decompose_above`]: a dependent group heavier
/// than this many atoms is taken apart rather than built directly (measured
/// on the arbiter family; see the benches).
pub(crate) const HEAVY: usize = 24;

/// Antecedents with fewer states than this are distributed over the
/// conjuncts of their consequent (see [`Composer::implied_conjuncts`]).
const DISTRIBUTE_BELOW: usize = 16;

/// A clock that is absent where `std::time::Instant` is unavailable
/// (wasm32-unknown-unknown): timings then read zero.
#[derive(Copy, Clone)]
struct Clock(#[cfg(not(target_arch = "wasm32"))] std::time::Instant);

impl Clock {
    fn start() -> Clock {
        Clock(
            #[cfg(not(target_arch = "wasm32"))]
            std::time::Instant::now(),
        )
    }

    fn micros(self) -> u64 {
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.0.elapsed().as_micros() as u64
        }
        #[cfg(target_arch = "wasm32")]
        {
            0
        }
    }
}

/// The options of a construction that the composer reads (set through
/// [`crate::DfaBuilder`]).
#[derive(Clone, Debug)]
pub(crate) struct Options {
    /// See [`crate::DfaBuilder::max_nodes`].
    pub(crate) max_nodes: usize,
    /// See [`crate::DfaBuilder::compositional`].
    pub(crate) compositional: bool,
    /// See [`crate::DfaBuilder::split_threshold`].
    pub(crate) split_threshold: usize,
    /// See [`crate::DfaBuilder::decompose_above`].
    pub(crate) decompose_above: usize,
}

/// One construction: the options, the proposition order and the counters.
pub(crate) struct Composer<'a> {
    builder: &'a Options,
    props: &'a [String],
    pub(crate) stats: BuildStats,
}

impl<'a> Composer<'a> {
    pub(crate) fn new(builder: &'a Options, props: &'a [String]) -> Composer<'a> {
        Composer { builder, props, stats: BuildStats::default() }
    }

    /// The minimal DFA of `f` by the cheapest route the estimate finds.
    pub(crate) fn build(&mut self, f: &Formula) -> Result<Dfa, DfaError> {
        if !self.builder.compositional {
            return self.direct(f);
        }
        match f {
            Formula::And(_) => {
                let conjuncts = flatten(f, true, false);
                let limit = self.builder.decompose_above;
                // Fewer conjuncts than the split threshold, light in all: no
                // grouping can change the route.
                if conjuncts.len() < self.builder.split_threshold && weight(f) <= limit {
                    return self.direct(f);
                }
                let groups = independent_groups(&conjuncts);
                if groups.len() < self.builder.split_threshold && groups.iter().all(|g| weight(g) <= limit) {
                    // As written: conjunct order is atom order, which the
                    // direct construction's speed depends on.
                    return self.direct(f);
                }
                self.groups(&groups)
            }
            _ if weight(f) <= self.builder.decompose_above => self.direct(f),
            _ => self.decompose(f),
        }
    }

    /// A conjunction of independent groups (no two share a proposition).
    /// Many groups are halved and the halves combined (large automata build
    /// faster from smaller tables); light groups are built directly
    /// together, heavy ones taken apart.
    fn groups(&mut self, groups: &[Formula]) -> Result<Dfa, DfaError> {
        if groups.len() >= self.builder.split_threshold {
            let (left, right) = groups.split_at(groups.len() / 2);
            let a = self.groups(left)?;
            if a.is_empty() {
                return Ok(a);
            }
            let b = self.groups(right)?;
            return self.product(&a, &b, BoolOp::And);
        }
        let (heavy, light): (Vec<&Formula>, Vec<&Formula>) =
            groups.iter().partition(|g| weight(g) > self.builder.decompose_above);
        if heavy.is_empty() {
            return self.direct(&Formula::and_all(light.into_iter().cloned()));
        }
        let mut parts = Vec::new();
        if !light.is_empty() {
            parts.push(self.direct(&Formula::and_all(light.into_iter().cloned()))?);
        }
        for g in heavy {
            let d = self.decompose(g)?;
            if d.is_empty() {
                return Ok(d);
            }
            parts.push(d);
        }
        self.combine(parts, BoolOp::And)
    }

    /// A heavy formula taken apart at its Boolean structure. Temporal
    /// operators that do not distribute are built directly whatever their
    /// weight.
    fn decompose(&mut self, f: &Formula) -> Result<Dfa, DfaError> {
        match f {
            Formula::And(_) | Formula::Or(_) | Formula::Always(_) | Formula::Eventually(_) => {
                let conj = matches!(f, Formula::And(_) | Formula::Always(_));
                let items = flatten(f, conj, true);
                if items.len() < 2 {
                    return match items.first() {
                        Some(g) if g != f => self.build(g),
                        Some(g) => self.direct(g),
                        None => Ok(self.constant(conj)),
                    };
                }
                let op = if conj { BoolOp::And } else { BoolOp::Or };
                let mut parts = Vec::new();
                for chunk in pack(&items, self.builder.decompose_above) {
                    let d = self.chunk(&chunk, conj)?;
                    // An empty conjunct or a universal disjunct decides it.
                    if (conj && d.is_empty()) || (!conj && d.is_universal()) {
                        return Ok(d);
                    }
                    parts.push(d);
                }
                self.combine(parts, op)
            }
            Formula::Not(g) => Ok(self.build(g)?.complement()),
            Formula::Implies(a, b) => {
                let a = self.build(a)?;
                if a.is_empty() {
                    return Ok(self.constant(true));
                }
                if a.is_universal() {
                    return self.build(b);
                }
                let items = flatten(b, true, true);
                if items.len() >= 2 && a.num_states() < DISTRIBUTE_BELOW {
                    return self.implied_conjuncts(&a, &items);
                }
                let b = self.build(b)?;
                if a.is_universal() || b.is_universal() {
                    return Ok(b);
                }
                self.product(&a, &b, BoolOp::Implies)
            }
            Formula::Iff(a, b) => {
                let a = self.build(a)?;
                let b = self.build(b)?;
                Ok(self.product(&a, &b, BoolOp::Xor)?.complement())
            }
            _ => self.direct(f),
        }
    }

    /// `a -> (b1 && ... && bk)` as `(a -> b1) && ... && (a -> bk)`, for a
    /// small antecedent: each part has at most `|a|` times the states of its
    /// conjunct, so does every partial conjunction (it is `a` implying the
    /// conjunction so far), and parts that are valid drop out, often all of
    /// them (an assumption the guarantees hold under one by one).
    fn implied_conjuncts(&mut self, a: &Dfa, items: &[Formula]) -> Result<Dfa, DfaError> {
        let mut parts = Vec::new();
        for chunk in pack(items, self.builder.decompose_above) {
            let b = self.chunk(&chunk, true)?;
            if b.is_universal() {
                continue;
            }
            let part = self.product(a, &b, BoolOp::Implies)?;
            if part.is_empty() {
                return Ok(part);
            }
            if !part.is_universal() {
                parts.push(part);
            }
        }
        self.combine(parts, BoolOp::And)
    }

    /// One chunk of [`pack`]: a single operand by [`Composer::build`],
    /// several light ones (joined by `&&` when `conj`, else `||`) directly.
    fn chunk(&mut self, chunk: &[Formula], conj: bool) -> Result<Dfa, DfaError> {
        match chunk {
            [one] => self.build(one),
            many => self.direct(&if conj {
                Formula::and_all(many.iter().cloned())
            } else {
                Formula::or_all(many.iter().cloned())
            }),
        }
    }

    /// Combines `parts` by `op`, always the two smallest first (ties by
    /// position, so the order is deterministic).
    fn combine(&mut self, mut parts: Vec<Dfa>, op: BoolOp) -> Result<Dfa, DfaError> {
        let deciding = |d: &Dfa| if op == BoolOp::And { d.is_empty() } else { d.is_universal() };
        while parts.len() > 1 {
            let mut by_size: Vec<usize> = (0..parts.len()).collect();
            by_size.sort_by_key(|&i| (parts[i].num_states(), i));
            let (lo, hi) = (by_size[0].min(by_size[1]), by_size[0].max(by_size[1]));
            let b = parts.remove(hi);
            let a = parts.remove(lo);
            let d = self.product(&a, &b, op)?;
            if deciding(&d) {
                return Ok(d);
            }
            parts.insert(lo, d);
        }
        Ok(parts.pop().unwrap_or_else(|| self.constant(op == BoolOp::And)))
    }

    fn product(&mut self, a: &Dfa, b: &Dfa, op: BoolOp) -> Result<Dfa, DfaError> {
        let clock = Clock::start();
        let (d, pairs) = a.product_counted(b, op)?;
        self.stats.products += 1;
        self.stats.largest_product = self.stats.largest_product.max(pairs);
        self.stats.product_us += clock.micros();
        let limit = self.builder.max_nodes;
        if d.num_diagram_nodes() > limit || d.num_states() > limit {
            return Err(DfaError::TooLarge { limit });
        }
        Ok(d)
    }

    fn direct(&mut self, f: &Formula) -> Result<Dfa, DfaError> {
        let clock = Clock::start();
        let (dfa, s) = direct::build(f, self.props.to_vec(), self.builder.max_nodes)?;
        let st = &mut self.stats;
        st.atoms += s.atoms;
        st.state_bdd_nodes += s.state_bdd_nodes;
        st.unminimised_states += s.unminimised_states;
        st.construction_nodes += s.construction_nodes;
        st.refinement_rounds = st.refinement_rounds.max(s.refinement_rounds);
        st.components += 1;
        st.direct_us += clock.micros();
        Ok(dfa)
    }

    fn constant(&self, accept: bool) -> Dfa {
        Dfa::constant(self.props.to_vec(), accept)
    }
}

/// The operands of a conjunction (`conj`) or disjunction, nested ones of the
/// same kind flattened, with `distribute` also `G` over a conjunction
/// (`G(a && b)` is `G a && G b`) and `F` over a disjunction, and neutral constants
/// (`true` in a conjunction, `false` in a disjunction) dropped.
fn flatten(f: &Formula, conj: bool, distribute: bool) -> Vec<Formula> {
    let mut out = Vec::new();
    let mut stack: Vec<(Formula, bool)> = vec![(f.clone(), false)];
    // The flag marks operands under a distributed `G` (or `F`).
    while let Some((g, wrapped)) = stack.pop() {
        let wrap = |h: Formula| {
            if !wrapped {
                h
            } else if conj {
                h.always()
            } else {
                h.eventually()
            }
        };
        match g {
            Formula::And(parts) if conj => stack.extend(parts.into_iter().rev().map(|p| (p, wrapped))),
            Formula::Or(parts) if !conj => stack.extend(parts.into_iter().rev().map(|p| (p, wrapped))),
            Formula::Always(body) if distribute && conj && matches!(*body, Formula::And(_)) => {
                stack.push((*body, true))
            }
            Formula::Eventually(body) if distribute && !conj && matches!(*body, Formula::Or(_)) => {
                stack.push((*body, true))
            }
            Formula::True if conj => {}
            Formula::False if !conj => {}
            other => out.push(wrap(other)),
        }
    }
    out
}

/// Consecutive operands packed into chunks of at most `limit` atoms in all
/// (a heavier operand is a chunk of its own).
fn pack(items: &[Formula], limit: usize) -> Vec<Vec<Formula>> {
    let mut chunks: Vec<Vec<Formula>> = Vec::new();
    let mut current: Vec<Formula> = Vec::new();
    let mut load = 0;
    for item in items {
        let w = weight(item);
        if !current.is_empty() && load + w > limit {
            chunks.push(std::mem::take(&mut current));
            load = 0;
        }
        current.push(item.clone());
        load += w;
    }
    if !current.is_empty() {
        chunks.push(current);
    }
    chunks
}

/// The atoms the direct construction would use for `f`, estimated
/// syntactically: distinct propositions and distinct temporal sub-formulas
/// (told apart by a structural hash; a collision only lowers the estimate).
pub(crate) fn weight(f: &Formula) -> usize {
    fn walk(f: &Formula, seen: &mut FxHashSet<u64>) -> u64 {
        let (tag, temporal) = match f {
            Formula::True => (1, false),
            Formula::False => (2, false),
            Formula::Prop(p) => {
                let mut h = FxHasher::default();
                p.hash(&mut h);
                let x = mix(h.finish() ^ 3);
                seen.insert(x);
                return x;
            }
            Formula::Not(_) => (4, false),
            Formula::And(_) => (5, false),
            Formula::Or(_) => (6, false),
            Formula::Implies(..) => (7, false),
            Formula::Iff(..) => (8, false),
            Formula::Next(_) => (9, true),
            Formula::WeakNext(_) => (10, true),
            Formula::Until(..) => (11, true),
            Formula::Release(..) => (12, true),
            Formula::Eventually(_) => (13, true),
            Formula::Always(_) => (14, true),
        };
        let mut x = mix(tag);
        for c in f.children() {
            x = mix(x.rotate_left(5) ^ walk(c, seen));
        }
        if temporal {
            seen.insert(x);
        }
        x
    }
    let mut seen = FxHashSet::default();
    walk(f, &mut seen);
    seen.len()
}

/// The conjuncts grouped into connected components of "share a
/// proposition", in order of first conjunct; each group as one formula.
/// Conjuncts without propositions form a group of their own.
pub(crate) fn independent_groups(conjuncts: &[Formula]) -> Vec<Formula> {
    let mut sets = UnionFind::new(conjuncts.len());
    let mut owner: FxHashMap<String, usize> = FxHashMap::default();
    let mut propless: Option<usize> = None;
    for (i, c) in conjuncts.iter().enumerate() {
        let props = c.propositions();
        if props.is_empty() {
            sets.union(*propless.get_or_insert(i), i);
        }
        for p in props {
            sets.union(*owner.entry(p).or_insert(i), i);
        }
    }
    let mut groups: Vec<Vec<Formula>> = Vec::new();
    let mut group_of_root: FxHashMap<usize, usize> = FxHashMap::default();
    for (i, c) in conjuncts.iter().enumerate() {
        let root = sets.find(i);
        let next = groups.len();
        let g = *group_of_root.entry(root).or_insert(next);
        if g == groups.len() {
            groups.push(Vec::new());
        }
        groups[g].push(c.clone());
    }
    groups.into_iter().map(Formula::and_all).collect()
}
