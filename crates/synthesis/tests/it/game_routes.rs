//! The symbolic game construction (valuation classes from the DFA's diagram
//! paths) against the explicit one (every valuation stepped), its oracle:
//! the same nodes, groups (sizes, smallest valuations, order) and
//! successors, on every shipped scenario, generated kitchens and random
//! explicit-MDP scenarios.

use layout::parse_scenario;
use synthesis::{Game, Options, Synthesis, synthesize};

use crate::assumptions::random_scenario;
use crate::{Rng, shipped};

fn same_game(out: &Synthesis, what: &str) {
    let g = &out.game;
    let restarts: Vec<_> = g.roots[1..].iter().map(|r| g.p1[r.0 as usize].robot).collect();
    let e = Game::build_explicit(&out.mdp, &out.dfa, &g.human, &restarts);
    assert_eq!(g.roots, e.roots, "{what}: roots");
    assert_eq!(g.p1, e.p1, "{what}: player-1 nodes");
    assert_eq!(g.p2, e.p2, "{what}: player-2 nodes");
    assert_eq!(g.groups, e.groups, "{what}: groups");
    assert_eq!(g.succ, e.succ, "{what}: successors");
    assert_eq!(g.accepting, e.accepting, "{what}: acceptance");
    // And each group's valuations, from its cubes, are those stepping every
    // valuation finds, as many as its size, from its witness on.
    for (i, grp) in g.groups.iter().enumerate().take(3000) {
        let e = synthesis::GroupId(i as u32);
        let vals = g.valuations_of(e, &out.mdp, &out.dfa);
        assert_eq!(vals, g.valuations_of_explicit(e, &out.mdp, &out.dfa), "{what}: group {i}");
        assert_eq!((vals.len() as u64, vals[0]), (grp.size, grp.witness), "{what}: group {i}");
    }
}

#[test]
fn the_symbolic_game_equals_the_explicit_one_on_shipped_and_generated_kitchens() {
    let no_plan = Options { skip_next_move: true, ..Options::default() };
    for (name, src) in shipped() {
        let out = synthesize(&parse_scenario(&src).unwrap(), &no_plan).unwrap();
        same_game(&out, &name);
    }
    for n in 3..=7 {
        let src = layout::generated_kitchen(n);
        let out = synthesize(&parse_scenario(&src).unwrap(), &no_plan).unwrap();
        same_game(&out, &format!("generated {n}"));
    }
}

#[test]
fn the_symbolic_game_equals_the_explicit_one_on_random_scenarios() {
    let mut rng = Rng(0x6a3e);
    let mut compared = 0;
    for i in 0..300 {
        let src = random_scenario(&mut rng);
        if let Ok(out) = synthesize(&parse_scenario(&src).unwrap(), &Options::default()) {
            same_game(&out, &format!("case {i}:\n{src}"));
            compared += 1;
        }
    }
    assert!(compared > 80, "{compared} realizable cases compared");
}
