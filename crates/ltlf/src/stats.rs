//! Counters from one DFA construction.

use serde::Serialize;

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
