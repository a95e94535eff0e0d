//! [`DfaBuilder`]: the options of a construction and its entry point, which
//! checks the proposition order and hands the formula to the composer.

use crate::compose::{Composer, HEAVY, Options};
use crate::dd::{self, FxHashMap};
use crate::dfa::Dfa;
use crate::error::DfaError;
use crate::order::default_order;
use crate::stats::BuildStats;
use crate::syntax::Formula;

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
    options: Options,
}

impl Default for DfaBuilder {
    fn default() -> Self {
        DfaBuilder {
            order: None,
            options: Options {
                max_nodes: 1 << 26,
                compositional: true,
                split_threshold: DEFAULT_SPLIT_THRESHOLD,
                decompose_above: HEAVY,
            },
        }
    }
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
        self.options.max_nodes = limit.min(dd::MAX_INDEX);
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
        self.options.compositional = on;
        self
    }

    /// The fewest independent groups worth splitting (default 12, at
    /// least 2). Below it the direct construction is faster.
    pub fn split_threshold(mut self, groups: usize) -> DfaBuilder {
        self.options.split_threshold = groups.max(2);
        self
    }

    /// The weight above which a group of conjuncts that share propositions
    /// is taken apart rather than built directly (default 24). The weight
    /// is the number of distinct propositions and temporal sub-formulas, the
    /// atoms the direct construction would use. 0 takes every Boolean
    /// connective apart; `usize::MAX` never does. The result is the same.
    pub fn decompose_above(mut self, atoms: usize) -> DfaBuilder {
        self.options.decompose_above = atoms;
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
        let mut composer = Composer::new(&self.options, &props);
        let dfa = composer.build(f)?;
        Ok((dfa, composer.stats))
    }
}

impl Dfa {
    /// The minimal DFA of `f` with default options (see [`DfaBuilder`]).
    pub fn from_formula(f: &Formula) -> Result<Dfa, DfaError> {
        DfaBuilder::new().build(f)
    }
}
