//! The default proposition order of the decision diagrams.
//!
//! Diagram size depends heavily on the order. Propositions that occur in the
//! same propositional sub-formula (such as `a_i` and `b_i` in
//! `G !(a_i && b_i)`) interact in every letter, so they are kept adjacent:
//! propositions are grouped into the connected components of "occur together
//! in a maximal temporal-free sub-formula", components ordered by their first
//! appearance, and propositions within a component by first appearance.
//! Without such groups this is plain first-appearance order.

use crate::syntax::Formula;
use crate::union_find::UnionFind;

/// The heuristic proposition order of `f` (see module docs).
pub fn default_order(f: &Formula) -> Vec<String> {
    let props = f.propositions();
    let positions: std::collections::HashMap<&str, usize> =
        props.iter().enumerate().map(|(i, p)| (p.as_str(), i)).collect();
    let index = |p: &str| positions.get(p).copied().unwrap_or(0);
    // Union-find over first-appearance indices.
    let mut sets = UnionFind::new(props.len());
    let mut stack = vec![f];
    while let Some(g) = stack.pop() {
        if g.is_propositional() {
            let ps = g.propositions();
            for pair in ps.windows(2) {
                sets.union(index(&pair[0]), index(&pair[1]));
            }
        } else {
            stack.extend(g.children());
        }
    }
    let mut keyed: Vec<(usize, usize)> = (0..props.len()).map(|i| (sets.find(i), i)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| props[i].clone()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse;

    #[test]
    fn interacting_propositions_are_adjacent() {
        let f = parse("F a1 && F a2 && F a3 && G !(a1 && b1) && G !(a2 && b2) && G !(a3 && b3)").unwrap();
        assert_eq!(default_order(&f), ["a1", "b1", "a2", "b2", "a3", "b3"]);
    }

    #[test]
    fn independent_propositions_keep_first_appearance() {
        let f = parse("G (c -> X b) && F a").unwrap();
        assert_eq!(default_order(&f), ["c", "b", "a"]);
    }

    #[test]
    fn chained_groups_merge() {
        let f = parse("G (a -> b) && F (b && c) && F d && G (c || e)").unwrap();
        assert_eq!(default_order(&f), ["a", "b", "c", "e", "d"]);
    }
}
