//! Integration tests of the layout crate: the study kitchen, the rules, and
//! scenario errors with their positions.

mod bad_input;
mod humans;
mod rules;
