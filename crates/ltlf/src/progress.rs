//! States of the unminimised DFA and their symbolic derivatives (progression).
//!
//! A state is a formula about the rest of the trace. Reading a letter `σ`
//! moves from `φ` to `prog(φ, σ)`; a state accepts when the rest is empty and
//! `φ` holds on the empty trace (MONA's rule: see `semantics`).
//!
//! States are kept **propositionally canonical**: a state is a reduced,
//! hash-consed BDD over *atoms*, the temporal building blocks of the formula
//! (positive literals, `X ψ` and `φ U ψ`; `F`, `G`, `R` and `WX` are
//! expressed through them by `F ψ = true U ψ`, `G ψ = !F !ψ`,
//! `φ R ψ = !(!φ U !ψ)`, `WX ψ = !X !ψ`). The atoms are fixed once the formula
//! is read, so there are finitely many states, and Boolean-equivalent states
//! are one state. (Syntactic normalisation modulo associativity,
//! commutativity and idempotence is not enough: `WX(a U c) R F b` progresses
//! into ever deeper `x || (y && (x || ...))`.)
//!
//! [`Progression::delta`] computes `prog(φ, ·)` for all letters at once, as a
//! decision diagram over the propositions whose terminals are states. For
//! `u = σ·u'`: `u ⊨ X ψ` iff `u'` is non-empty and `u' ⊨ ψ`, so
//! `prog(X ψ) = ψ && F true` (just `ψ` when `ψ` already excludes the empty
//! trace); `prog(φ U ψ) = prog(ψ) || (prog(φ) && φ U ψ)`; a literal's
//! derivative tests the letter. `prog` commutes with every Boolean
//! connective and the empty-trace value is a Boolean homomorphism, so a
//! state node `ite(atom, hi, lo)` has derivative
//! `ite(prog(atom), prog(hi), prog(lo))`, taken terminal-wise.
//!
//! **Invariant:** an atom's arguments only use atoms created before it, so
//! atom order (the BDD variable order) is a topological order of the
//! sub-formula relation.

use crate::dd::{Cache, FxHashMap, Ref, Store};
use crate::syntax::Formula;

/// The terminals of the state BDDs.
pub(crate) const FALSE: Ref = Ref::leaf(0);
pub(crate) const TRUE: Ref = Ref::leaf(1);

/// The most atoms a formula may have (the BDD operations recurse along
/// paths through the atoms).
pub(crate) const MAX_ATOMS: usize = 4096;

#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
enum Atom {
    /// A proposition, by variable index.
    Lit(u32),
    /// `X ψ`, with `ψ` a state BDD.
    Next(Ref),
    /// `φ U ψ`.
    Until(Ref, Ref),
}

/// Why the formula could not be read.
#[derive(Debug)]
pub(crate) enum ReadError {
    TooManyAtoms,
}

/// Atoms, state BDDs over them, and the derivative diagrams over letters.
pub(crate) struct Progression {
    atoms: Vec<Atom>,
    atom_index: FxHashMap<Atom, u32>,
    /// State BDDs: variables are atom indices, terminals `FALSE`/`TRUE`.
    pub(crate) states: Store,
    /// Empty-trace value of each state-BDD node.
    eps: Vec<bool>,
    ite_memo: Cache,
    /// Derivative diagrams: variables are propositions, terminals are
    /// encoded state BDDs (see [`encode`]).
    pub(crate) letters: Store,
    mt_memo: Cache,
    /// Derivative of each atom and of each state-BDD node (`None`: not yet).
    atom_delta: Vec<Option<Ref>>,
    node_delta: Vec<Option<Ref>>,
    /// The atom `F true` ("the rest is non-empty").
    nonempty: Ref,
}

/// A state BDD as a derivative-diagram terminal payload.
pub(crate) fn encode(s: Ref) -> Ref {
    if s.is_leaf() { Ref::leaf(s.payload()) } else { Ref::leaf(s.index() as u32 + 2) }
}

/// The inverse of [`encode`], from a terminal's payload.
pub(crate) fn decode(payload: u32) -> Ref {
    if payload < 2 { Ref::leaf(payload) } else { Ref::node(payload - 2) }
}

impl Progression {
    pub(crate) fn new() -> Progression {
        let mut p = Progression {
            atoms: Vec::new(),
            atom_index: FxHashMap::default(),
            states: Store::default(),
            eps: Vec::new(),
            ite_memo: Cache::new(),
            letters: Store::default(),
            mt_memo: Cache::new(),
            atom_delta: Vec::new(),
            node_delta: Vec::new(),
            nonempty: FALSE,
        };
        p.nonempty = p.until(TRUE, TRUE).unwrap_or(FALSE);
        p
    }

    pub(crate) fn num_atoms(&self) -> usize {
        self.atoms.len()
    }

    /// Whether state `s` holds on the empty trace.
    pub(crate) fn accepts_empty(&self, s: Ref) -> bool {
        if s.is_leaf() { s == TRUE } else { self.eps[s.index()] }
    }

    fn atom(&mut self, a: Atom) -> Result<Ref, ReadError> {
        let id = match self.atom_index.get(&a) {
            Some(&id) => id,
            None => {
                if self.atoms.len() >= MAX_ATOMS {
                    return Err(ReadError::TooManyAtoms);
                }
                let id = self.atoms.len() as u32;
                self.atoms.push(a);
                self.atom_delta.push(None);
                self.atom_index.insert(a, id);
                id
            }
        };
        Ok(self.mk(id, FALSE, TRUE))
    }

    /// A state-BDD node, recording its empty-trace value when it is new.
    /// Every atom is false on the empty trace.
    fn mk(&mut self, var: u32, lo: Ref, hi: Ref) -> Ref {
        let before = self.states.len();
        let r = self.states.mk(var, lo, hi);
        if self.states.len() > before {
            let e = self.accepts_empty(lo);
            self.eps.push(e);
            self.node_delta.push(None);
        }
        r
    }

    /// `if f then g else h` on state BDDs.
    pub(crate) fn ite(&mut self, f: Ref, g: Ref, h: Ref) -> Ref {
        if f == TRUE || g == h {
            return g;
        }
        if f == FALSE {
            return h;
        }
        if g == TRUE && h == FALSE {
            return f;
        }
        // `atom && g` with the atom above `g`: one node, no recursion.
        if !f.is_leaf() && h == FALSE {
            let n = self.states.nodes[f.index()];
            if n.lo == FALSE && n.hi == TRUE && n.var < self.states.var(g) {
                return self.mk(n.var, FALSE, g);
            }
        }
        if let Some(r) = self.ite_memo.get(f, g, h) {
            return r;
        }
        let (var, [f0, g0, h0], [f1, g1, h1]) = self.states.split3(f, g, h);
        let lo = self.ite(f0, g0, h0);
        let hi = self.ite(f1, g1, h1);
        let r = self.mk(var, lo, hi);
        self.ite_memo.put(f, g, h, r);
        self.ite_memo.fit(self.states.len());
        r
    }

    fn and(&mut self, a: Ref, b: Ref) -> Ref {
        self.ite(a, b, FALSE)
    }

    fn or(&mut self, a: Ref, b: Ref) -> Ref {
        self.ite(a, TRUE, b)
    }

    fn not(&mut self, a: Ref) -> Ref {
        self.ite(a, FALSE, TRUE)
    }

    fn until(&mut self, a: Ref, b: Ref) -> Result<Ref, ReadError> {
        match (a, b) {
            (_, FALSE) => Ok(FALSE),
            (_, TRUE) => self.atom(Atom::Until(TRUE, TRUE)),
            _ => self.atom(Atom::Until(a, b)),
        }
    }

    /// The state BDD of `f`; `vars` maps every proposition of `f` to its
    /// variable index. Sub-formulas shared in the tree are read once.
    pub(crate) fn read(
        &mut self,
        f: &Formula,
        vars: &FxHashMap<String, u32>,
        memo: &mut FxHashMap<*const Formula, Ref>,
    ) -> Result<Ref, ReadError> {
        if let Some(&r) = memo.get(&(f as *const Formula)) {
            return Ok(r);
        }
        let r = match f {
            Formula::True => TRUE,
            Formula::False => FALSE,
            Formula::Prop(p) => self.atom(Atom::Lit(vars.get(p).copied().unwrap_or(u32::MAX - 1)))?,
            Formula::Not(g) => {
                let g = self.read(g, vars, memo)?;
                self.not(g)
            }
            Formula::And(gs) | Formula::Or(gs) => {
                let conj = matches!(f, Formula::And(_));
                let mut acc = if conj { TRUE } else { FALSE };
                for g in gs {
                    let g = self.read(g, vars, memo)?;
                    acc = if conj { self.and(acc, g) } else { self.or(acc, g) };
                }
                acc
            }
            Formula::Implies(a, b) => {
                let (a, b) = (self.read(a, vars, memo)?, self.read(b, vars, memo)?);
                self.ite(a, b, TRUE)
            }
            Formula::Iff(a, b) => {
                let (a, b) = (self.read(a, vars, memo)?, self.read(b, vars, memo)?);
                let nb = self.not(b);
                self.ite(a, b, nb)
            }
            Formula::Next(g) => {
                let g = self.read(g, vars, memo)?;
                self.atom(Atom::Next(g))?
            }
            Formula::WeakNext(g) => {
                let g = self.read(g, vars, memo)?;
                let ng = self.not(g);
                let x = self.atom(Atom::Next(ng))?;
                self.not(x)
            }
            Formula::Until(a, b) => {
                let (a, b) = (self.read(a, vars, memo)?, self.read(b, vars, memo)?);
                self.until(a, b)?
            }
            Formula::Release(a, b) => {
                let (a, b) = (self.read(a, vars, memo)?, self.read(b, vars, memo)?);
                let (na, nb) = (self.not(a), self.not(b));
                let u = self.until(na, nb)?;
                self.not(u)
            }
            Formula::Eventually(g) => {
                let g = self.read(g, vars, memo)?;
                self.until(TRUE, g)?
            }
            Formula::Always(g) => {
                let g = self.read(g, vars, memo)?;
                let ng = self.not(g);
                let u = self.until(TRUE, ng)?;
                self.not(u)
            }
        };
        memo.insert(f as *const Formula, r);
        Ok(r)
    }

    /// `ite` lifted terminal-wise to derivative diagrams.
    fn mt_ite(&mut self, x: Ref, h: Ref, l: Ref) -> Ref {
        if x.is_leaf() {
            let s = decode(x.payload());
            if s == TRUE {
                return h;
            }
            if s == FALSE {
                return l;
            }
        }
        if h == l {
            return h;
        }
        if x.is_leaf() && h.is_leaf() && l.is_leaf() {
            let (sx, sh, sl) = (decode(x.payload()), decode(h.payload()), decode(l.payload()));
            let s = self.ite(sx, sh, sl);
            return encode(s);
        }
        if x.is_leaf() && l.is_leaf() {
            return self.mt_map(x, h, l);
        }
        if let Some(r) = self.mt_memo.get(x, h, l) {
            return r;
        }
        let (var, [x0, h0, l0], [x1, h1, l1]) = self.letters.split3(x, h, l);
        let lo = self.mt_ite(x0, h0, l0);
        let hi = self.mt_ite(x1, h1, l1);
        let r = self.letters.mk(var, lo, hi);
        self.mt_memo.put(x, h, l, r);
        self.mt_memo.fit(self.letters.len());
        r
    }

    /// [`Self::mt_ite`] when `x` and `l` are terminals, the common case: a
    /// map over the diagram `h` (the then-branch of a conjunction).
    fn mt_map(&mut self, x: Ref, h: Ref, l: Ref) -> Ref {
        if h.is_leaf() {
            let s = self.ite(decode(x.payload()), decode(h.payload()), decode(l.payload()));
            return encode(s);
        }
        if let Some(r) = self.mt_memo.get(x, h, l) {
            return r;
        }
        let n = self.letters.nodes[h.index()];
        let lo = self.mt_map(x, n.lo, l);
        let hi = self.mt_map(x, n.hi, l);
        let r = self.letters.mk(n.var, lo, hi);
        self.mt_memo.put(x, h, l, r);
        self.mt_memo.fit(self.letters.len());
        r
    }

    /// The derivative of state `s`: a diagram from letters to successor states.
    pub(crate) fn delta(&mut self, s: Ref) -> Ref {
        if s.is_leaf() {
            return encode(s);
        }
        if let Some(r) = self.node_delta[s.index()] {
            return r;
        }
        let n = self.states.nodes[s.index()];
        let dx = self.delta_atom(n.var);
        let dh = self.delta(n.hi);
        let dl = self.delta(n.lo);
        let r = self.mt_ite(dx, dh, dl);
        self.node_delta[s.index()] = Some(r);
        r
    }

    fn delta_atom(&mut self, a: u32) -> Ref {
        if let Some(r) = self.atom_delta[a as usize] {
            return r;
        }
        let r = match self.atoms[a as usize] {
            Atom::Lit(var) => self.letters.mk(var, encode(FALSE), encode(TRUE)),
            Atom::Next(g) => {
                // The rest must be non-empty and satisfy `g`; when `g` already
                // excludes the empty trace, that is just `g`.
                let s = if self.accepts_empty(g) { self.and(g, self.nonempty) } else { g };
                encode(s)
            }
            Atom::Until(x, y) => {
                let me = self.mk(a, FALSE, TRUE);
                let (dx, dy) = (self.delta(x), self.delta(y));
                let stay = self.mt_ite(dx, encode(me), encode(FALSE));
                self.mt_ite(dy, encode(TRUE), stay)
            }
        };
        self.atom_delta[a as usize] = Some(r);
        r
    }
}
