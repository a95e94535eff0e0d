//! Integration tests of the kitchen crate.
