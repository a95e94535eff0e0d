//! The compositional route (parts built directly, combined by minimised
//! products) against the direct construction and the trace semantics, on
//! random formulas, the generated arbiter family and three published
//! benchmark formulas whose minimal sizes MONA gives.

use ltlf::semantics::satisfies;
use ltlf::{Dfa, DfaBuilder, Formula, families, parse};
use proptest::prelude::*;

use crate::strategies::{PROPS, config, formula};

fn abc() -> Vec<String> {
    PROPS.iter().map(|p| p.to_string()).collect()
}

fn direct(f: &Formula) -> Dfa {
    DfaBuilder::new().compositional(false).build(f).unwrap()
}

/// Every state count and every transition equal, by all routes.
fn assert_routes_agree(f: &Formula, order: Vec<String>) -> Result<(), TestCaseError> {
    let reference = DfaBuilder::new().compositional(false).proposition_order(order.clone()).build(f).unwrap();
    for above in [0, 1, 4, 24] {
        let d = DfaBuilder::new().decompose_above(above).proposition_order(order.clone()).build(f).unwrap();
        prop_assert_eq!(&d, &reference, "{} decomposed above {} atoms", f, above);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn decomposed_formulas_give_the_direct_automaton(f in formula(&PROPS, 5)) {
        assert_routes_agree(&f, abc())?;
    }

    /// Long dependent conjunctions and disjunctions, the shape the
    /// compositional route is for.
    #[test]
    fn decomposed_conjunctions_give_the_direct_automaton(
        parts in proptest::collection::vec(formula(&PROPS, 3), 2..6),
        or in any::<bool>(),
    ) {
        let f = if or { Formula::Or(parts) } else { Formula::And(parts) };
        assert_routes_agree(&f, abc())?;
    }

    #[test]
    fn decomposed_arbiter_agrees_with_semantics(trace in proptest::collection::vec(0u64..128, 0..8)) {
        // Seven propositions: r1..r3, g1..g3 and s.
        let f = families::arbiter(3, false);
        let dfa = DfaBuilder::new().decompose_above(0).build(&f).unwrap();
        let props: Vec<&str> = dfa.propositions().iter().map(String::as_str).collect();
        prop_assert_eq!(dfa.accepts(&trace), satisfies(&f, &props, &trace), "trace {:?}", trace);
    }
}

#[test]
fn arbiter_family_has_two_to_the_n_plus_three_states_and_is_valid_under_its_assumption() {
    for n in 2..=12 {
        let guarantees = Dfa::from_formula(&families::arbiter(n, false)).unwrap();
        assert_eq!(guarantees.num_states(), (1 << n) + 3, "n = {n}");
        let spec = Dfa::from_formula(&families::arbiter(n, true)).unwrap();
        assert_eq!(spec.num_states(), 1, "n = {n}");
        assert!(spec.is_universal(), "n = {n}");
    }
}

#[test]
fn arbiter_family_equals_the_direct_construction() {
    for n in 2..=4 {
        for assumption in [false, true] {
            let f = families::arbiter(n, assumption);
            assert_eq!(Dfa::from_formula(&f).unwrap(), direct(&f), "n = {n}, assumption {assumption}");
        }
    }
}

/// The published formulas: MONA's minimal sizes, by every threshold.
#[test]
fn benchmark_formulas_have_monas_sizes() {
    for (src, states) in [
        (include_str!("../data/arbiter-515.ltlf"), 515),
        (include_str!("../data/arbiter-valid.ltlf"), 1),
        (include_str!("../data/lisa-3375.ltlf"), 3375),
    ] {
        let f = parse(src).unwrap();
        let default = Dfa::from_formula(&f).unwrap();
        assert_eq!(default.num_states(), states);
        for above in [0, 12, 48] {
            assert_eq!(DfaBuilder::new().decompose_above(above).build(&f).unwrap(), default, "above {above}");
        }
    }
}

#[test]
fn lisa_conjunction_equals_the_direct_construction() {
    let f = parse(include_str!("../data/lisa-3375.ltlf")).unwrap();
    assert_eq!(Dfa::from_formula(&f).unwrap(), direct(&f));
}

#[test]
fn benchmark_arbiter_agrees_with_semantics_on_sampled_traces() {
    let f = parse(include_str!("../data/arbiter-515.ltlf")).unwrap();
    let dfa = Dfa::from_formula(&f).unwrap();
    let props: Vec<&str> = dfa.propositions().iter().map(String::as_str).collect();
    // A fixed linear congruential sequence of letters; short traces with
    // few requests and grants, so that both verdicts occur.
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut verdicts = [0usize; 2];
    for _ in 0..3000 {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let len = (x >> 60) as usize % 6;
        let trace: Vec<u64> = (0..len)
            .map(|_| {
                x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                (x >> 20) & (x >> 40) & ((1 << props.len()) - 1)
            })
            .collect();
        let expected = satisfies(&f, &props, &trace);
        assert_eq!(dfa.accepts(&trace), expected, "trace {trace:?}");
        verdicts[usize::from(expected)] += 1;
    }
    assert!(verdicts[0] > 100 && verdicts[1] > 100, "{verdicts:?}");
}

/// Regression: one derivative construction over all 76 atoms of this
/// specification made 1.2 million state-BDD nodes for 515 states.
#[test]
fn arbiter_specification_is_built_from_small_parts() {
    let f = parse(include_str!("../data/arbiter-515.ltlf")).unwrap();
    let (dfa, stats) = DfaBuilder::new().build_with_stats(&f).unwrap();
    assert_eq!(dfa.num_states(), 515);
    assert!(stats.products > 0 && stats.components > 1, "{stats:?}");
    assert!(stats.state_bdd_nodes < 20_000, "{stats:?}");
    assert!(stats.largest_product < 4 * 515, "{stats:?}");
}

/// An implication whose antecedent is unsatisfiable is valid: the
/// consequent is never built. (The arbiter's own assumption is not such an
/// antecedent: it holds on the empty trace.)
#[test]
fn empty_antecedent_skips_the_consequent() {
    let Formula::Implies(_, guarantees) = families::arbiter(8, false) else { unreachable!() };
    let f = Formula::Implies(Box::new(parse("F s && G !s").unwrap()), guarantees);
    let (dfa, stats) = DfaBuilder::new().build_with_stats(&f).unwrap();
    assert!(dfa.is_universal());
    assert_eq!((stats.components, stats.products), (1, 0), "{stats:?}");
}

/// The families the direct construction wins stay on it.
#[test]
fn light_groups_stay_on_the_direct_route() {
    for f in [families::f_family(10), families::study_shape(8), parse("G (a -> X b) && F c && a U b").unwrap()] {
        let (_, stats) = DfaBuilder::new().build_with_stats(&f).unwrap();
        assert_eq!((stats.components, stats.products), (1, 0), "{f}");
    }
}

#[test]
fn constants_and_emptiness() {
    let props = vec!["a".to_string()];
    assert!(Dfa::constant(props.clone(), false).is_empty());
    assert!(Dfa::constant(props.clone(), true).is_universal());
    assert_eq!(
        Dfa::constant(props.clone(), true),
        DfaBuilder::new().proposition_order(props).build(&Formula::True).unwrap()
    );
    assert!(Dfa::from_formula(&parse("F a && G !a").unwrap()).unwrap().is_empty());
    assert!(!Dfa::from_formula(&parse("F a").unwrap()).unwrap().is_empty());
}
