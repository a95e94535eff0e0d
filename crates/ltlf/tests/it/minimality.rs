//! Minimality, completeness and reachability, checked with explicit-alphabet
//! algorithms that share nothing with the symbolic minimiser; and the
//! compositional cross-check `DFA(f && g) = DFA(f) x DFA(g)`.

use ltlf::{BoolOp, Dfa, DfaBuilder, Formula, StateId};
use proptest::prelude::*;

use crate::strategies::{PROPS, config, formula};

/// Explicit transition table (every letter of the alphabet).
fn table(dfa: &Dfa) -> Vec<Vec<usize>> {
    let letters = 1u64 << dfa.propositions().len();
    dfa.states().map(|s| (0..letters).map(|l| dfa.step(s, l).0 as usize).collect()).collect()
}

/// Table-filling: returns a pair of equivalent states, if any.
fn equivalent_pair(dfa: &Dfa) -> Option<(usize, usize)> {
    let t = table(dfa);
    let n = t.len();
    let acc: Vec<bool> = dfa.states().map(|s| dfa.is_accepting(s)).collect();
    let mut distinct = vec![vec![false; n]; n];
    for p in 0..n {
        for q in 0..n {
            distinct[p][q] = acc[p] != acc[q];
        }
    }
    let mut changed = true;
    while changed {
        changed = false;
        for p in 0..n {
            for q in 0..n {
                if !distinct[p][q] && (0..t[p].len()).any(|l| distinct[t[p][l]][t[q][l]]) {
                    distinct[p][q] = true;
                    changed = true;
                }
            }
        }
    }
    (0..n).flat_map(|p| (p + 1..n).map(move |q| (p, q))).find(|&(p, q)| !distinct[p][q])
}

/// Every state reachable from the initial one.
fn all_reachable(dfa: &Dfa) -> bool {
    let t = table(dfa);
    let mut seen = vec![false; t.len()];
    let mut stack = vec![dfa.initial().0 as usize];
    seen[stack[0]] = true;
    while let Some(s) = stack.pop() {
        for &n in &t[s] {
            if !seen[n] {
                seen[n] = true;
                stack.push(n);
            }
        }
    }
    seen.iter().all(|&b| b)
}

fn abc() -> Vec<String> {
    PROPS.iter().map(|p| p.to_string()).collect()
}

fn build(f: &Formula) -> Dfa {
    DfaBuilder::new().proposition_order(abc()).build(f).unwrap()
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn no_two_states_are_equivalent(f in formula(&PROPS, 5)) {
        let dfa = build(&f);
        prop_assert_eq!(equivalent_pair(&dfa), None, "{}", f);
        prop_assert!(all_reachable(&dfa), "{}", f);
    }

    /// Edge guards are disjoint covers: each letter lies in exactly one cube
    /// of exactly one edge, and that edge's target is `step`'s answer.
    #[test]
    fn edge_guards_partition_the_alphabet(f in formula(&PROPS, 4)) {
        let dfa = build(&f);
        for s in dfa.states() {
            let edges = dfa.edges(s);
            for l in 0..8u64 {
                let hits: Vec<StateId> = edges
                    .iter()
                    .flat_map(|e| e.guard.iter().filter(move |c| c.contains(l)).map(move |_| e.target))
                    .collect();
                prop_assert_eq!(hits, vec![dfa.step(s, l)]);
            }
        }
    }

    /// Successor witnesses lead to their targets, and the targets are exactly
    /// the states `step` reaches over the whole alphabet.
    #[test]
    fn successor_witnesses_are_sound_and_complete(f in formula(&PROPS, 5)) {
        let dfa = build(&f);
        for s in dfa.states() {
            let witnesses = dfa.successor_witnesses(s);
            for &(t, letter) in &witnesses {
                prop_assert_eq!(dfa.step(s, letter), t);
            }
            let mut reached: Vec<StateId> = (0..8u64).map(|l| dfa.step(s, l)).collect();
            reached.sort_unstable();
            reached.dedup();
            prop_assert_eq!(witnesses.iter().map(|w| w.0).collect::<Vec<_>>(), reached.clone());
            prop_assert_eq!(dfa.successors(s), reached);
        }
    }

    /// The direct construction of a conjunction equals the product of the
    /// conjuncts' automata (canonical numbering makes them identical).
    #[test]
    fn conjunction_equals_product_of_conjuncts(f in formula(&PROPS, 4), g in formula(&PROPS, 4)) {
        let direct = DfaBuilder::new()
            .proposition_order(abc())
            .compositional(false)
            .build(&Formula::And(vec![f.clone(), g.clone()]))
            .unwrap();
        let product = build(&f).product(&build(&g), BoolOp::And).unwrap();
        prop_assert_eq!(&direct, &product);
        let disj = build(&Formula::Or(vec![f.clone(), g.clone()]));
        prop_assert_eq!(&disj, &build(&f).product(&build(&g), BoolOp::Or).unwrap());
        prop_assert_eq!(build(&f.clone().not()), build(&f).complement());
    }
}

#[test]
fn equivalent_formulas_give_identical_automata() {
    let pairs = [
        ("F a && F b", "F b && F a"),
        ("G !(a && b)", "!F (a && b)"),
        ("a U b", "!(!a R !b)"),
        ("F a", "true U a"),
        ("G a", "false R a"),
        ("X a", "!WX !a"),
        ("a -> b", "!a || b"),
    ];
    for (x, y) in pairs {
        let (fx, fy) = (ltlf::parse(x).unwrap(), ltlf::parse(y).unwrap());
        assert_eq!(build(&fx), build(&fy), "{x} vs {y}");
        assert_eq!(build(&fx).difference_witness(&build(&fy)).unwrap(), None);
    }
}

#[test]
fn difference_witness_is_a_shortest_distinguishing_word() {
    let f = build(&ltlf::parse("F a").unwrap());
    let g = build(&ltlf::parse("X F a").unwrap());
    let w = f.difference_witness(&g).unwrap().expect("languages differ");
    assert_eq!(w.len(), 1);
    assert_ne!(f.accepts(&w), g.accepts(&w));
}

#[test]
fn product_rejects_mismatched_orders() {
    let f = DfaBuilder::new().proposition_order(vec!["a".into(), "b".into()]).build(&ltlf::parse("a").unwrap());
    let g = DfaBuilder::new().proposition_order(vec!["b".into(), "a".into()]).build(&ltlf::parse("a").unwrap());
    assert!(matches!(f.unwrap().product(&g.unwrap(), BoolOp::And), Err(ltlf::DfaError::PropositionMismatch(..))));
}
