//! Shared proptest strategies: random formulas over a few propositions.

use ltlf::Formula;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// Propositions used by the random formulas.
pub const PROPS: [&str; 3] = ["a", "b", "c"];

/// A fixed-seed configuration with no failure-persistence files.
pub fn config(cases: u32) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(0x5eed_ad71), failure_persistence: None, ..Config::default() }
}

/// Random formulas over `props` of depth at most `depth`.
pub fn formula(props: &'static [&'static str], depth: u32) -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        1 => Just(Formula::True),
        1 => Just(Formula::False),
        8 => proptest::sample::select(props).prop_map(Formula::prop),
    ];
    leaf.prop_recursive(depth, 48, 3, |inner| {
        let boxed = |f: fn(Box<Formula>) -> Formula| inner.clone().prop_map(move |g| f(Box::new(g)));
        let pair = |f: fn(Box<Formula>, Box<Formula>) -> Formula| {
            (inner.clone(), inner.clone()).prop_map(move |(a, b)| f(Box::new(a), Box::new(b)))
        };
        prop_oneof![
            boxed(Formula::Not),
            boxed(Formula::Next),
            boxed(Formula::WeakNext),
            boxed(Formula::Eventually),
            boxed(Formula::Always),
            proptest::collection::vec(inner.clone(), 2..4).prop_map(Formula::And),
            proptest::collection::vec(inner.clone(), 2..4).prop_map(Formula::Or),
            pair(Formula::Implies),
            pair(Formula::Iff),
            pair(Formula::Until),
            pair(Formula::Release),
        ]
    })
}
