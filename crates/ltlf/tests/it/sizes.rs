//! Known minimal-DFA sizes.

use ltlf::{Dfa, DfaBuilder, DfaError, Formula, parse};

/// The robot's task in the study kitchen (paper Eq. 1-3).
pub const STUDY: &str = "F buns_r && F patty_r && F lettuce_r && F (ketchup_r && ketchup_h) && F tomato_r && \
    G !(buns_r && buns_h) && G !(patty_r && patty_h) && G !(lettuce_r && lettuce_h) && G !(tomato_r && tomato_h)";

fn f_family(n: usize) -> Formula {
    Formula::and_all((1..=n).map(|i| Formula::prop(format!("a{i}")).eventually()))
}

#[test]
fn study_formula_has_33_states_and_one_accepting() {
    let dfa = Dfa::from_formula(&parse(STUDY).unwrap()).unwrap();
    assert_eq!(dfa.num_states(), 33);
    assert_eq!(dfa.accepting_states().len(), 1);
    assert!(!dfa.is_accepting(dfa.initial()));
    // Exactly one rejecting sink: a non-accepting state that only loops.
    let sinks: Vec<_> = dfa.states().filter(|&s| !dfa.is_accepting(s) && dfa.successors(s) == vec![s]).collect();
    assert_eq!(sinks.len(), 1);
}

#[test]
fn conjunction_of_n_eventualities_has_2_pow_n_states() {
    for n in 1..=12 {
        let dfa = Dfa::from_formula(&f_family(n)).unwrap();
        assert_eq!(dfa.num_states(), 1 << n, "n = {n}");
        assert_eq!(dfa.accepting_states().len(), 1);
    }
}

#[test]
fn study_shape_has_2_pow_n_plus_sink_states() {
    for n in 1..=8 {
        let goals = (1..=n).map(|i| Formula::prop(format!("a{i}")).eventually());
        let safety = (1..=n)
            .map(|i| Formula::And(vec![Formula::prop(format!("a{i}")), Formula::prop(format!("b{i}"))]).not().always());
        let dfa = Dfa::from_formula(&Formula::and_all(goals.chain(safety))).unwrap();
        assert_eq!(dfa.num_states(), (1 << n) + 1, "n = {n}");
    }
}

#[test]
fn mutual_exclusion_invariant_has_2_states() {
    let dfa = Dfa::from_formula(&parse("G !(a && b)").unwrap()).unwrap();
    assert_eq!(dfa.num_states(), 2);
    assert!(dfa.is_accepting(dfa.initial()));
}

#[test]
fn trivial_languages() {
    for (src, states, accepting_initial) in
        [("true", 1, true), ("false", 1, false), ("a", 3, false), ("!a", 3, true), ("G a", 2, true), ("F a", 2, false)]
    {
        let dfa = Dfa::from_formula(&parse(src).unwrap()).unwrap();
        assert_eq!(dfa.num_states(), states, "{src}");
        assert_eq!(dfa.is_accepting(dfa.initial()), accepting_initial, "{src}");
    }
}

#[test]
fn extra_propositions_in_the_order_are_dont_cares() {
    let order = ["x", "a", "y"].map(String::from).to_vec();
    let dfa = DfaBuilder::new().proposition_order(order).build(&parse("F a").unwrap()).unwrap();
    assert_eq!(dfa.num_states(), 2);
    assert_eq!(dfa.propositions(), ["x", "a", "y"]);
    assert!(dfa.accepts(&[0b010]));
    assert!(!dfa.accepts(&[0b101]));
}

#[test]
fn bad_proposition_orders_are_errors() {
    let f = parse("F a && F b").unwrap();
    let missing = DfaBuilder::new().proposition_order(vec!["a".into()]).build(&f);
    assert_eq!(missing.unwrap_err(), DfaError::MissingProposition("b".into()));
    let dup = DfaBuilder::new().proposition_order(vec!["a".into(), "b".into(), "a".into()]).build(&f);
    assert_eq!(dup.unwrap_err(), DfaError::DuplicateProposition("a".into()));
}

#[test]
fn node_budget_is_enforced() {
    let err = DfaBuilder::new().max_nodes(100).build(&f_family(10)).unwrap_err();
    assert_eq!(err, DfaError::TooLarge { limit: 100 });
}

#[test]
fn deep_api_built_formula_is_an_error_not_a_crash() {
    let mut f = Formula::prop("a");
    for _ in 0..100_000 {
        f = f.next();
    }
    assert!(matches!(Dfa::from_formula(&f), Err(DfaError::TooDeep { .. })));
    // Dropping a 100 000-deep Box chain recursively would overflow; unwind it.
    let mut cur = f;
    while let Formula::Next(inner) = cur {
        cur = *inner;
    }
}

#[test]
fn exports_are_deterministic_and_well_formed() {
    let f = parse(STUDY).unwrap();
    let a = Dfa::from_formula(&f).unwrap();
    let b = Dfa::from_formula(&f).unwrap();
    let ja = serde_json::to_string(&a.to_json()).unwrap();
    assert_eq!(ja, serde_json::to_string(&b.to_json()).unwrap());
    assert_eq!(a.to_dot(), b.to_dot());
    let v: serde_json::Value = serde_json::from_str(&ja).unwrap();
    assert_eq!(v["states"].as_array().unwrap().len(), 33);
    assert_eq!(v["propositions"].as_array().unwrap().len(), 10);
    assert!(a.to_dot().starts_with("digraph dfa {"));
    assert_eq!(a.to_dot().matches("doublecircle").count(), 1);
}

#[test]
fn minimisation_merges_equivalent_progression_states() {
    // Progression reaches Boolean-distinct but equivalent states here, so the
    // exact refinement (not the one-round fast path) must merge them.
    for (src, minimal, unminimised) in [("F (a && X F b) && F b", 3, 5), ("(a U b) || (F b && X a)", 6, 7)] {
        let (dfa, stats) = DfaBuilder::new().build_with_stats(&parse(src).unwrap()).unwrap();
        assert_eq!((dfa.num_states(), stats.unminimised_states), (minimal, unminimised), "{src}");
        assert!(stats.refinement_rounds >= 2, "{src}");
    }
}

#[test]
fn already_minimal_automata_are_confirmed_in_one_round() {
    let (dfa, stats) = DfaBuilder::new().compositional(false).build_with_stats(&f_family(8)).unwrap();
    assert_eq!(dfa.num_states(), 256);
    assert_eq!((stats.unminimised_states, stats.refinement_rounds, stats.components), (256, 1, 1));
}

fn study_shape(n: usize) -> Formula {
    let goals = (1..=n).map(|i| Formula::prop(format!("a{i}")).eventually());
    let safety = (1..=n)
        .map(|i| Formula::And(vec![Formula::prop(format!("a{i}")), Formula::prop(format!("b{i}"))]).not().always());
    Formula::and_all(goals.chain(safety))
}

#[test]
fn independent_conjuncts_are_built_by_components_with_the_same_result() {
    let split = |k| DfaBuilder::new().split_threshold(k);
    for (f, threshold, components) in [
        (f_family(12), 12, 2),
        (f_family(9), 2, 9),
        (f_family(9), 3, 5), // 9 -> 4 (2, 2) + 5 (2, 3 -> (1, 2))
        (study_shape(6), 2, 6),
        (parse(STUDY).unwrap(), 2, 5),
    ] {
        let (by_parts, stats) = split(threshold).build_with_stats(&f).unwrap();
        assert_eq!(stats.components, components, "{f}");
        let direct = DfaBuilder::new().compositional(false).build(&f).unwrap();
        assert_eq!(by_parts, direct, "{f}");
        assert_eq!(
            serde_json::to_string(&by_parts.to_json()).unwrap(),
            serde_json::to_string(&direct.to_json()).unwrap()
        );
    }
    // Below the threshold the whole formula is built directly.
    assert_eq!(DfaBuilder::new().build_with_stats(&f_family(11)).unwrap().1.components, 1);
    // Proposition-free conjuncts form one group of their own; here it is
    // empty (`X true && WX false`), which stops the conjunction before `F b`.
    let f = parse("F a && X true && F b && WX false").unwrap();
    let (d, stats) = split(2).build_with_stats(&f).unwrap();
    assert_eq!(stats.components, 2);
    assert!(d.is_empty());
    assert_eq!(d, DfaBuilder::new().compositional(false).build(&f).unwrap());
    // Shared propositions keep conjuncts together.
    let (_, stats) = split(2).build_with_stats(&parse("F a && G (a -> b) && F c").unwrap()).unwrap();
    assert_eq!(stats.components, 2);
}
