//! Hash-consed, normalised formulas in negation normal form and their
//! symbolic derivatives (progression), the states of the unminimised DFA.
//!
//! A state is a formula about the rest of the trace. Reading a letter `σ`
//! moves from `φ` to `prog(φ, σ)`, and a state accepts when the rest is empty
//! and `φ` holds on the empty trace (MONA's rule: see `semantics`). Instead of
//! one letter at a time, [`Formulas::delta`] computes `prog(φ, ·)` for all
//! letters at once, as a decision diagram whose terminals are formulas.
//!
//! For `u = σ·u'`: `u ⊨ X ψ` iff `u'` is non-empty and `u' ⊨ ψ`, so
//! `prog(X ψ) = ψ ∧ F true` (`F true` is "non-empty"); `u ⊨ WX ψ` iff `u'` is
//! empty or `u' ⊨ ψ`, so `prog(WX ψ) = ψ ∨ G false` (`G false` is "empty");
//! `U`, `R`, `F`, `G` unfold as usual. Because the empty-trace value is a
//! Boolean homomorphism, these rules are exact for MONA's semantics.
//!
//! **Invariant:** formulas are interned: two structurally equal normalised
//! formulas have the same [`Fid`]. Normalisation flattens `∧`/`∨`, sorts and
//! deduplicates operands, folds constants and complementary literals, and
//! drops `F true` from a conjunction that already excludes the empty trace
//! (dually `G false` from a disjunction that already admits it).

use crate::dd::{FxHashMap, Ref, Store};
use crate::syntax::Formula;

/// Index of an interned formula.
pub(crate) type Fid = u32;

pub(crate) const FALSE: Fid = 0;
pub(crate) const TRUE: Fid = 1;

#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
enum Kind {
    False,
    True,
    Lit {
        var: u32,
        positive: bool,
    },
    /// Operands are `kids[start..start + len]`, sorted and distinct.
    And {
        start: u32,
        len: u32,
    },
    Or {
        start: u32,
        len: u32,
    },
    Next(Fid),
    WeakNext(Fid),
    Until(Fid, Fid),
    Release(Fid, Fid),
    Eventually(Fid),
    Always(Fid),
}

/// Marks a formula whose derivative is not computed yet.
const NO_DELTA: Ref = Ref::leaf(u32::MAX >> 1);

/// The interned formula store with the memoised derivative of each formula.
pub(crate) struct Formulas {
    kinds: Vec<Kind>,
    /// Whether each formula holds on the empty trace.
    eps: Vec<bool>,
    kids: Vec<Fid>,
    /// Hash of a formula's content -> the first formula with that hash.
    table: FxHashMap<u64, Fid>,
    /// Next formula with the same hash (collision chain), or `u32::MAX`.
    chain: Vec<Fid>,
    delta: Vec<Ref>,
    and_memo: FxHashMap<u64, Ref>,
    or_memo: FxHashMap<u64, Ref>,
    scratch: Vec<Fid>,
    /// `F true` and `G false`, the non-empty and empty markers.
    nonempty: Fid,
    empty: Fid,
    /// The decision diagrams of the derivatives.
    pub(crate) dd: Store,
}

fn content_hash(kind: &Kind, kids: &[Fid]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = crate::dd::FxHasher::default();
    match kind {
        Kind::And { .. } => {
            h.write_u8(1);
            kids.hash(&mut h);
        }
        Kind::Or { .. } => {
            h.write_u8(2);
            kids.hash(&mut h);
        }
        other => other.hash(&mut h),
    }
    h.finish()
}

impl Formulas {
    pub(crate) fn new() -> Formulas {
        let mut f = Formulas {
            kinds: Vec::new(),
            eps: Vec::new(),
            kids: Vec::new(),
            table: FxHashMap::default(),
            chain: Vec::new(),
            delta: Vec::new(),
            and_memo: FxHashMap::default(),
            or_memo: FxHashMap::default(),
            scratch: Vec::new(),
            nonempty: 0,
            empty: 0,
            dd: Store::default(),
        };
        let fls = f.intern(Kind::False, &[]);
        let tru = f.intern(Kind::True, &[]);
        debug_assert_eq!((fls, tru), (FALSE, TRUE));
        f.nonempty = f.intern(Kind::Eventually(TRUE), &[]);
        f.empty = f.intern(Kind::Always(FALSE), &[]);
        f
    }

    pub(crate) fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Whether formula `f` holds on the empty trace.
    pub(crate) fn accepts_empty(&self, f: Fid) -> bool {
        self.eps[f as usize]
    }

    fn operands(&self, f: Fid) -> Option<&[Fid]> {
        match self.kinds[f as usize] {
            Kind::And { start, len } | Kind::Or { start, len } => {
                Some(&self.kids[start as usize..(start + len) as usize])
            }
            _ => None,
        }
    }

    /// Interns a formula; for `And`/`Or`, `ops` are the operands (already
    /// normalised) and the `start`/`len` in `kind` are ignored.
    fn intern(&mut self, kind: Kind, ops: &[Fid]) -> Fid {
        let hash = content_hash(&kind, ops);
        let is_and = matches!(kind, Kind::And { .. });
        let is_nary = matches!(kind, Kind::And { .. } | Kind::Or { .. });
        let head = self.table.get(&hash).copied();
        let mut cur = head.unwrap_or(u32::MAX);
        while cur != u32::MAX {
            let k = self.kinds[cur as usize];
            let same = if is_nary {
                matches!((k, is_and), (Kind::And { .. }, true) | (Kind::Or { .. }, false))
                    && self.operands(cur) == Some(ops)
            } else {
                k == kind
            };
            if same {
                return cur;
            }
            cur = self.chain[cur as usize];
        }
        let id = self.kinds.len() as Fid;
        let eps = |f: Fid| self.eps[f as usize];
        let (kind, e) = match kind {
            Kind::False => (kind, false),
            Kind::True => (kind, true),
            Kind::Lit { .. } => (kind, false),
            Kind::And { .. } | Kind::Or { .. } => {
                let e = if is_and { ops.iter().all(|&o| eps(o)) } else { ops.iter().any(|&o| eps(o)) };
                let start = self.kids.len() as u32;
                self.kids.extend_from_slice(ops);
                let len = ops.len() as u32;
                (if is_and { Kind::And { start, len } } else { Kind::Or { start, len } }, e)
            }
            Kind::Next(_) | Kind::Until(..) | Kind::Eventually(_) => (kind, false),
            Kind::WeakNext(_) | Kind::Release(..) | Kind::Always(_) => (kind, true),
        };
        self.kinds.push(kind);
        self.eps.push(e);
        self.chain.push(head.unwrap_or(u32::MAX));
        self.table.insert(hash, id);
        self.delta.push(NO_DELTA);
        id
    }

    fn lit(&mut self, var: u32, positive: bool) -> Fid {
        self.intern(Kind::Lit { var, positive }, &[])
    }

    /// The normalised conjunction (`conj = true`) or disjunction of `ops`.
    pub(crate) fn mk_nary(&mut self, conj: bool, ops: &[Fid]) -> Fid {
        let (unit, zero) = if conj { (TRUE, FALSE) } else { (FALSE, TRUE) };
        let mut s = std::mem::take(&mut self.scratch);
        s.clear();
        for &o in ops {
            match (self.kinds[o as usize], conj) {
                (Kind::And { start, len }, true) | (Kind::Or { start, len }, false) => {
                    s.extend_from_slice(&self.kids[start as usize..(start + len) as usize]);
                }
                _ => s.push(o),
            }
        }
        s.retain(|&o| o != unit);
        let result = 'done: {
            if s.contains(&zero) {
                break 'done zero;
            }
            s.sort_unstable();
            s.dedup();
            // x && !x = false, x || !x = true, for literals.
            for &o in &s {
                if let Kind::Lit { var, positive } = self.kinds[o as usize] {
                    let hash = content_hash(&Kind::Lit { var, positive: !positive }, &[]);
                    if self.table.contains_key(&hash) {
                        let mut cur = self.table[&hash];
                        while cur != u32::MAX {
                            if self.kinds[cur as usize] == (Kind::Lit { var, positive: !positive }) {
                                if s.binary_search(&cur).is_ok() {
                                    break 'done zero;
                                }
                                break;
                            }
                            cur = self.chain[cur as usize];
                        }
                    }
                }
            }
            // `F true` is implied by any conjunct that excludes the empty
            // trace; `G false` implies any disjunct that admits it.
            let marker = if conj { self.nonempty } else { self.empty };
            if s.len() > 1 && s.contains(&marker) {
                let redundant = s.iter().any(|&o| o != marker && self.eps[o as usize] != conj);
                if redundant {
                    s.retain(|&o| o != marker);
                }
            }
            match s.len() {
                0 => unit,
                1 => s[0],
                _ => {
                    let kind = if conj { Kind::And { start: 0, len: 0 } } else { Kind::Or { start: 0, len: 0 } };
                    let ops = s.clone();
                    self.intern(kind, &ops)
                }
            }
        };
        self.scratch = s;
        result
    }

    /// Converts `f` (of polarity `positive`) to negation normal form.
    /// `vars` maps propositions to variable indices; every proposition of `f`
    /// must be in it.
    pub(crate) fn from_formula(
        &mut self,
        f: &Formula,
        positive: bool,
        vars: &FxHashMap<String, u32>,
        memo: &mut FxHashMap<(*const Formula, bool), Fid>,
    ) -> Fid {
        let key = (f as *const Formula, positive);
        if let Some(&id) = memo.get(&key) {
            return id;
        }
        let id = match f {
            Formula::True => {
                if positive {
                    TRUE
                } else {
                    FALSE
                }
            }
            Formula::False => {
                if positive {
                    FALSE
                } else {
                    TRUE
                }
            }
            Formula::Prop(p) => {
                let var = vars.get(p).copied().unwrap_or(u32::MAX);
                self.lit(var, positive)
            }
            Formula::Not(g) => self.from_formula(g, !positive, vars, memo),
            Formula::And(gs) | Formula::Or(gs) => {
                let ops: Vec<Fid> = gs.iter().map(|g| self.from_formula(g, positive, vars, memo)).collect();
                let conj = matches!(f, Formula::And(_)) == positive;
                self.mk_nary(conj, &ops)
            }
            Formula::Implies(a, b) => {
                // a -> b  =  !a || b;  !(a -> b) = a && !b
                let na = self.from_formula(a, !positive, vars, memo);
                let b = self.from_formula(b, positive, vars, memo);
                self.mk_nary(!positive, &[na, b])
            }
            Formula::Iff(a, b) => {
                // a <-> b = (a && b) || (!a && !b); !(a <-> b) = (a && !b) || (!a && b)
                let pa = self.from_formula(a, true, vars, memo);
                let na = self.from_formula(a, false, vars, memo);
                let pb = self.from_formula(b, positive, vars, memo);
                let nb = self.from_formula(b, !positive, vars, memo);
                let l = self.mk_nary(true, &[pa, pb]);
                let r = self.mk_nary(true, &[na, nb]);
                self.mk_nary(false, &[l, r])
            }
            Formula::Next(g) => {
                // !X g = WX !g
                let g = self.from_formula(g, positive, vars, memo);
                self.intern(if positive { Kind::Next(g) } else { Kind::WeakNext(g) }, &[])
            }
            Formula::WeakNext(g) => {
                let g = self.from_formula(g, positive, vars, memo);
                self.intern(if positive { Kind::WeakNext(g) } else { Kind::Next(g) }, &[])
            }
            Formula::Until(a, b) | Formula::Release(a, b) => {
                // !(a U b) = !a R !b
                let a = self.from_formula(a, positive, vars, memo);
                let b = self.from_formula(b, positive, vars, memo);
                let until = matches!(f, Formula::Until(..)) == positive;
                self.temporal(if until { Kind::Until(a, b) } else { Kind::Release(a, b) })
            }
            Formula::Eventually(g) | Formula::Always(g) => {
                let g = self.from_formula(g, positive, vars, memo);
                let ev = matches!(f, Formula::Eventually(_)) == positive;
                self.temporal(if ev { Kind::Eventually(g) } else { Kind::Always(g) })
            }
        };
        memo.insert(key, id);
        id
    }

    /// Interns a temporal formula, folding trivial cases.
    fn temporal(&mut self, kind: Kind) -> Fid {
        match kind {
            Kind::Until(_, FALSE) | Kind::Eventually(FALSE) => FALSE,
            Kind::Release(_, TRUE) | Kind::Always(TRUE) => TRUE,
            Kind::Until(_, b) if b == TRUE => self.nonempty,
            Kind::Release(_, FALSE) => self.empty,
            Kind::Until(TRUE, b) => self.intern(Kind::Eventually(b), &[]),
            Kind::Release(FALSE, b) => self.intern(Kind::Always(b), &[]),
            Kind::Eventually(g) if matches!(self.kinds[g as usize], Kind::Eventually(_)) => g,
            Kind::Always(g) if matches!(self.kinds[g as usize], Kind::Always(_)) => g,
            k => self.intern(k, &[]),
        }
    }

    /// Conjunction (`conj`) or disjunction of two derivative diagrams.
    fn apply(&mut self, conj: bool, a: Ref, b: Ref) -> Ref {
        let (absorb, unit) = if conj { (FALSE, TRUE) } else { (TRUE, FALSE) };
        if a.is_leaf() {
            let p = a.payload();
            if p == absorb {
                return a;
            }
            if p == unit {
                return b;
            }
        }
        if b.is_leaf() {
            let p = b.payload();
            if p == absorb {
                return b;
            }
            if p == unit {
                return a;
            }
        }
        if a == b {
            return a;
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        if a.is_leaf() && b.is_leaf() {
            let f = self.mk_nary(conj, &[a.payload(), b.payload()]);
            return Ref::leaf(f);
        }
        let key = (u64::from(a.bits()) << 32) | u64::from(b.bits());
        let memo = if conj { &self.and_memo } else { &self.or_memo };
        if let Some(&r) = memo.get(&key) {
            return r;
        }
        let var = self.dd.var(a).min(self.dd.var(b));
        let (a0, a1) = self.dd.cofactors(a, var);
        let (b0, b1) = self.dd.cofactors(b, var);
        let lo = self.apply(conj, a0, b0);
        let hi = self.apply(conj, a1, b1);
        let r = self.dd.mk(var, lo, hi);
        if conj {
            self.and_memo.insert(key, r);
        } else {
            self.or_memo.insert(key, r);
        }
        r
    }

    /// The derivative of `f`: a diagram mapping each letter to the formula
    /// that the rest of the trace must satisfy.
    pub(crate) fn delta(&mut self, f: Fid) -> Ref {
        let memo = self.delta[f as usize];
        if memo != NO_DELTA {
            return memo;
        }
        let r = match self.kinds[f as usize] {
            Kind::False | Kind::True => Ref::leaf(f),
            Kind::Lit { var, positive } => {
                let (lo, hi) = if positive { (FALSE, TRUE) } else { (TRUE, FALSE) };
                self.dd.mk(var, Ref::leaf(lo), Ref::leaf(hi))
            }
            Kind::And { start, len } | Kind::Or { start, len } => {
                let conj = matches!(self.kinds[f as usize], Kind::And { .. });
                self.delta_nary(conj, start as usize, len as usize)
            }
            Kind::Next(g) => {
                let g = self.mk_nary(true, &[g, self.nonempty]);
                Ref::leaf(g)
            }
            Kind::WeakNext(g) => {
                let g = self.mk_nary(false, &[g, self.empty]);
                Ref::leaf(g)
            }
            Kind::Eventually(g) => {
                let dg = self.delta(g);
                self.apply(false, dg, Ref::leaf(f))
            }
            Kind::Always(g) => {
                let dg = self.delta(g);
                self.apply(true, dg, Ref::leaf(f))
            }
            Kind::Until(a, b) => {
                let (da, db) = (self.delta(a), self.delta(b));
                let stay = self.apply(true, da, Ref::leaf(f));
                self.apply(false, db, stay)
            }
            Kind::Release(a, b) => {
                let (da, db) = (self.delta(a), self.delta(b));
                let stay = self.apply(false, da, Ref::leaf(f));
                self.apply(true, db, stay)
            }
        };
        self.delta[f as usize] = r;
        r
    }

    /// `δ(o_1 ∘ ... ∘ o_k) = δ(o_1) ∘ δ(o_2 ∘ ... ∘ o_k)`: the suffixes are
    /// interned formulas, so their derivatives are shared between states
    /// (a state's suffix is often itself a state). Iterative, so that long
    /// conjunctions cannot exhaust the stack.
    fn delta_nary(&mut self, conj: bool, start: usize, len: usize) -> Ref {
        let ops: Vec<Fid> = self.kids[start..start + len].to_vec();
        // Find the longest suffix whose derivative is already known.
        let mut suffixes: Vec<Fid> = Vec::new();
        let mut known = None;
        for i in 1..len - 1 {
            let s = self.mk_nary(conj, &ops[i..]);
            if self.delta[s as usize] != NO_DELTA {
                known = Some((i, self.delta[s as usize]));
                break;
            }
            suffixes.push(s);
        }
        let (mut i, mut acc) = match known {
            Some(k) => k,
            None => (len - 1, self.delta(ops[len - 1])),
        };
        while i > 0 {
            i -= 1;
            let d = self.delta(ops[i]);
            acc = self.apply(conj, d, acc);
            if i >= 1 {
                let s = suffixes[i - 1];
                self.delta[s as usize] = acc;
            }
        }
        acc
    }
}
