//! The advice tables: one versioned JSON document with everything the game
//! needs at runtime (the robot's MDP, the task DFA, the strategy, the advice
//! per player-2 node, the delivery and NextMove plans, the split for several
//! humans), byte-identical for the same scenario, with a content hash.
//!
//! This crate is the whole wire schema and its reader: every type serialised
//! into the tables is defined here. The `synthesis` crate computes the
//! tables; everything that only reads them (the kitchen's rules, the browser
//! game, Python's sessions) depends on this crate alone, so neither the
//! solver nor the LTLf construction is linked into them.
//!
//! ```
//! use tables::{DfaTable, MovePolicy, NamedCube};
//! use layout::{Dir, HumanMove};
//!
//! // The DFA of `F a` as a diagram: state 0 goes to 1 on `a`, 1 stays.
//! let dfa = DfaTable {
//!     propositions: vec!["a".into()],
//!     initial: 0,
//!     accepting: vec![1],
//!     states: Vec::new(),
//!     nodes: vec![[0, tables::LEAF, tables::LEAF | 1]],
//!     roots: vec![0, tables::LEAF | 1],
//! };
//! dfa.check().unwrap();
//! let letter = dfa.letter(|p| p == "a");
//! assert_eq!(dfa.step(0, letter), Some(1));
//! assert_eq!(dfa.step(0, 0), Some(0));
//!
//! // Advice is written as cubes by name.
//! let cube = NamedCube { pos: vec!["ketchup_h".into()], neg: vec![] };
//! assert_eq!(cube.display(), "ketchup_h");
//!
//! // The NextMove policy stores its keys as base-32 gaps.
//! let p = MovePolicy::encode(1, 0, Vec::new(), &[(3, HumanMove::Move(Dir::Up)), (40, HumanMove::Wait)]);
//! let (keys, moves) = p.decode().unwrap();
//! assert_eq!(keys, vec![3, 40]);
//! assert_eq!(moves, vec![HumanMove::Move(Dir::Up), HumanMove::Wait]);
//! ```

pub mod cube;
pub mod dfa;
pub mod document;
pub mod humans;
pub mod mdp;
pub mod plan;

pub use cube::NamedCube;
pub use dfa::{DfaEdge, DfaTable, LEAF};
pub use document::{
    AdviceEntry, FORMAT, Guarantee, Propositions, READABLE_VERSIONS, ScenarioInfo, StateCounts, StrategyEntry, Summary,
    Tables, TablesError, VERSION, VERSION_HUMANS, fnv1a64,
};
pub use humans::{DutyEntry, HumanReport, HumansTable, OrderCost, RefusedOrder, SplitEntry};
pub use mdp::{Mdp, MdpAction, MdpState, RobotStateId};
pub use plan::{
    BOUNDED_CROWD_RULE, BOUNDED_RULE, BoundedPlanner, Delivery, MovePolicy, NextMovePlan, PlanStep, PolicyError,
};
