//! Finite-trace LTL (LTLf): parsing, reference semantics, and translation to
//! minimal complete DFAs with symbolic transitions, in pure Rust.
//!
//! - [`parse`] reads the ltlf2dfa/MONA syntax (`F`, `G`, `X`, `WX`, `U`,
//!   `R`/`V`, `!`, `&&`, `||`, `->`, `<->`) into a [`Formula`]; errors carry
//!   a byte span and render with a caret ([`ParseError::render`]). Printing a
//!   formula ([`std::fmt::Display`]) and parsing it back gives it back.
//! - [`semantics::satisfies`] is the reference finite-trace semantics,
//!   including MONA's rule for the empty trace. It is the oracle of the tests.
//! - [`Dfa::from_formula`] (or [`DfaBuilder`]) builds the **minimal complete
//!   DFA**: derivatives of hash-consed normalised formulas, computed for all
//!   letters at once as multi-terminal decision diagrams whose nodes are
//!   shared by all states, then Moore partition refinement over the shared
//!   diagram. The alphabet `2^|AP|` is never enumerated. Where many temporal
//!   atoms interact (the long conjunctions of real specifications), the
//!   formula is taken apart at its Boolean structure and the parts' minimal
//!   DFAs combined by minimised products, as MONA does; the result is the
//!   same automaton ([`DfaBuilder::decompose_above`]).
//! - [`families`] generates the benchmark families, among them
//!   SYNTCOMP-style arbiter specifications.
//!
//! # Example
//!
//! The robot's task in the study kitchen of the paper: collect every
//! ingredient, ketchup together with the human, and never reach into the
//! same tray as the human.
//!
//! ```
//! use ltlf::{parse, Dfa};
//!
//! let task = parse(
//!     "F buns_r && F patty_r && F lettuce_r && F (ketchup_r && ketchup_h) && F tomato_r && \
//!      G !(buns_r && buns_h) && G !(patty_r && patty_h) && \
//!      G !(lettuce_r && lettuce_h) && G !(tomato_r && tomato_h)",
//! )?;
//! let dfa = Dfa::from_formula(&task)?;
//! assert_eq!(dfa.num_states(), 33); // 2^5 goal combinations and a collision sink
//! assert_eq!(dfa.accepting_states().len(), 1);
//!
//! // Letters are bitmasks over `dfa.propositions()`.
//! let letter = |props: &[&str]| {
//!     props.iter().map(|p| 1u64 << dfa.prop_id(p).unwrap().0).fold(0, |a, b| a | b)
//! };
//! let good = [
//!     letter(&["buns_r"]),
//!     letter(&["patty_r"]),
//!     letter(&["lettuce_r", "tomato_h"]),
//!     letter(&["ketchup_r", "ketchup_h"]),
//!     letter(&["tomato_r"]),
//! ];
//! assert!(dfa.accepts(&good));
//! let collision = [letter(&["buns_r", "buns_h"])];
//! assert!(!dfa.accepts(&collision));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod builder;
mod compose;
mod dd;
mod dfa;
mod direct;
mod error;
mod export;
pub mod families;
mod minimize;
mod order;
mod parse;
mod product;
mod progress;
pub mod semantics;
mod stats;
mod syntax;
mod union_find;

pub use builder::{DfaBuilder, MAX_FORMULA_DEPTH};
pub use dfa::{Cube, Dfa, Edge, PropId, StateId};
pub use error::DfaError;
pub use export::{DfaJson, Diagram, EdgeJson, StateJson};
pub use order::default_order;
pub use parse::{MAX_DEPTH, ParseError, ParseErrorKind, parse};
pub use product::BoolOp;
pub use stats::BuildStats;
pub use syntax::Formula;
