//! Integration tests of the `ltlf` crate: every check is against an
//! independent oracle (trace semantics, explicit-alphabet algorithms) or a
//! known answer.

mod bad_input;
mod compositional;
mod minimality;
mod semantics_oracle;
mod sizes;
mod strategies;
mod syntax;
