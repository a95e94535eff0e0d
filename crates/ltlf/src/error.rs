//! Why a DFA could not be built or combined.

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
