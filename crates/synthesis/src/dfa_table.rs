//! The task DFA in the tables' form: its shared decision diagram as the
//! LTLf crate builds it.

use tables::DfaTable;

/// From an automaton, in the current version's form.
pub(crate) fn of(dfa: &ltlf::Dfa) -> DfaTable {
    let d = dfa.diagram();
    DfaTable {
        propositions: dfa.propositions().to_vec(),
        initial: dfa.initial().0,
        accepting: dfa.accepting_states().iter().map(|s| s.0).collect(),
        states: Vec::new(),
        nodes: d.nodes,
        roots: d.roots,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tables' reader steps the diagram with its own copy of the leaf bit.
    #[test]
    fn the_tables_leaf_bit_is_the_diagrams() {
        assert_eq!(tables::LEAF, ltlf::Diagram::LEAF);
    }

    #[test]
    fn a_written_dfa_steps_as_the_automaton() {
        let f = ltlf::parse("F (a && X b) && G !(a && b)").unwrap();
        let dfa = ltlf::DfaBuilder::new().build(&f).unwrap();
        let t = of(&dfa);
        t.check().unwrap();
        let n = dfa.propositions().len();
        for q in 0..t.num_states() as u32 {
            for letter in 0..1u64 << n {
                let want = dfa.step(ltlf::StateId(q), letter).0;
                assert_eq!(t.step(q, letter), Some(want), "state {q}, letter {letter:b}");
            }
        }
    }
}
