//! Integration tests of the synthesis crate.

