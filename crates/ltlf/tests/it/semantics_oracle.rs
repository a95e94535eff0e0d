//! DFA acceptance equals the reference finite-trace semantics on every trace
//! up to length 6 over three propositions.

use ltlf::semantics::satisfies;
use ltlf::{Dfa, DfaBuilder, Formula, StateId};
use proptest::prelude::*;

use crate::strategies::{PROPS, config, formula};

const MAX_LEN: usize = 6;

/// Checks all traces over `props` up to `MAX_LEN` letters. Letters are
/// bitmasks over `props`; the DFA is built with exactly that order.
fn check_all_traces(f: &Formula, props: &[&str]) -> Result<(), String> {
    let order: Vec<String> = props.iter().map(|p| p.to_string()).collect();
    // Every construction route: direct; by components where the formula
    // has independent conjuncts (splitting at 2 groups forces it); and taken
    // apart at every Boolean connective, its parts combined by products
    // (decomposing above 0 atoms forces it).
    let routes = [
        DfaBuilder::new().compositional(false),
        DfaBuilder::new().split_threshold(2),
        DfaBuilder::new().split_threshold(2).decompose_above(0),
    ];
    for builder in routes {
        let dfa = builder.proposition_order(order.clone()).build(f).map_err(|e| e.to_string())?;
        check_dfa(&dfa, f, props)?;
    }
    Ok(())
}

fn check_dfa(dfa: &Dfa, f: &Formula, props: &[&str]) -> Result<(), String> {
    let letters = 1u64 << props.len();
    let mut trace: Vec<u64> = Vec::new();
    // Depth-first over all traces, carrying the DFA state of each prefix.
    fn walk(
        dfa: &Dfa,
        f: &Formula,
        props: &[&str],
        letters: u64,
        trace: &mut Vec<u64>,
        s: StateId,
    ) -> Result<(), String> {
        let expected = satisfies(f, props, trace);
        if dfa.is_accepting(s) != expected {
            return Err(format!("{f}: trace {trace:?}: dfa says {}, semantics {expected}", !expected));
        }
        if trace.len() == MAX_LEN {
            return Ok(());
        }
        for l in 0..letters {
            trace.push(l);
            walk(dfa, f, props, letters, trace, dfa.step(s, l))?;
            trace.pop();
        }
        Ok(())
    }
    walk(dfa, f, props, letters, &mut trace, dfa.initial())
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn dfa_agrees_with_semantics_on_all_short_traces(f in formula(&PROPS, 5)) {
        check_all_traces(&f, &PROPS).map_err(TestCaseError::fail)?;
    }

    /// The minimal DFA is unique up to isomorphism: any proposition order
    /// gives the same number of states, and the same language.
    #[test]
    fn state_count_does_not_depend_on_proposition_order(f in formula(&PROPS, 4)) {
        let a = DfaBuilder::new().proposition_order(vec!["a".into(), "b".into(), "c".into()]).build(&f).unwrap();
        let b = DfaBuilder::new().proposition_order(vec!["c".into(), "a".into(), "b".into()]).build(&f).unwrap();
        prop_assert_eq!(a.num_states(), b.num_states());
        check_all_traces(&f, &["c", "a", "b"]).map_err(TestCaseError::fail)?;
    }
}

#[test]
fn hand_picked_formulas_agree_with_semantics() {
    for src in [
        "F buns_r && G !(buns_r && buns_h)",
        "a U b",
        "a R b",
        "X a",
        "WX a",
        "X X WX false",
        "G (a -> X b)",
        "G (a -> WX b)",
        "F G a",
        "G F a",
        "!(a U (b R !c))",
        "(a <-> b) <-> c",
        "X (G a)",
        "WX (F a)",
        "true",
        "false",
        "!a",
        "X true",
        "WX false",
        "WX(a U c) R F b",
        "F (a && X F b) && F b",
        "(a U b) || (F b && X a)",
    ] {
        let f = ltlf::parse(src).unwrap();
        let props: Vec<String> = f.propositions();
        let props: Vec<&str> = props.iter().map(String::as_str).collect();
        check_all_traces(&f, &props).unwrap_or_else(|e| panic!("{e}"));
    }
}
