//! The symbolic game construction (valuation classes from the DFA's diagram
//! paths) against the explicit one (every valuation stepped), its oracle:
//! the same nodes, groups (sizes, smallest valuations, order) and
//! successors, on every shipped scenario, generated kitchens and random
//! explicit-MDP scenarios.

use layout::parse_scenario;
use synthesis::cover::{BitCube, minimal_cover, minimal_cover_of_cubes};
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
    let nh = g.human.len() as u32;
    for (i, grp) in g.groups.iter().enumerate().take(3000) {
        let e = synthesis::GroupId(i as u32);
        let vals = g.valuations_of(e, &out.mdp, &out.dfa);
        assert_eq!(vals, g.valuations_of_explicit(e, &out.mdp, &out.dfa), "{what}: group {i}");
        assert_eq!((vals.len() as u64, vals[0]), (grp.size, grp.witness), "{what}: group {i}");
        // The advice cover from the group's cubes is the one from its listed valuations.
        let cubes: Vec<BitCube> =
            g.cubes_of(e, &out.mdp, &out.dfa).into_iter().map(|(care, value)| BitCube { care, value }).collect();
        assert_eq!(minimal_cover_of_cubes(&cubes, nh), minimal_cover(&vals, nh), "{what}: cover of group {i}");
    }
    // And the union of each player-2 node's safety edges (the forbidden advice).
    for u in 0..g.p2.len().min(3000) {
        let forb: Vec<u32> =
            g.groups_of(synthesis::P2Id(u as u32)).filter(|&e| out.safety.removed[e as usize]).collect();
        if forb.is_empty() {
            continue;
        }
        let mut vals: Vec<u32> =
            forb.iter().flat_map(|&e| g.valuations_of_explicit(synthesis::GroupId(e), &out.mdp, &out.dfa)).collect();
        vals.sort_unstable();
        let cubes: Vec<BitCube> = forb
            .iter()
            .flat_map(|&e| g.cubes_of(synthesis::GroupId(e), &out.mdp, &out.dfa))
            .map(|(care, value)| BitCube { care, value })
            .collect();
        assert_eq!(minimal_cover_of_cubes(&cubes, nh), minimal_cover(&vals, nh), "{what}: forbidden at {u}");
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
    for n in 3..=8 {
        let f = layout::KitchenFamily::new(n, 1).unwrap();
        let out = synthesize(&parse_scenario(&f.scenario()).unwrap(), &no_plan).unwrap();
        same_game(&out, &f.to_string());
    }
}

#[test]
fn the_symbolic_game_equals_the_explicit_one_on_random_layouts() {
    // Family kitchens with the help tray anywhere, and slippery robots.
    let mut rng = Rng(0x1a7);
    for case in 0..12 {
        let n = 3 + rng.below(5) as usize;
        let f = layout::KitchenFamily { ingredients: n, humans: 1, help: rng.below(n as u64) as usize };
        let mut src = f.scenario();
        if rng.below(2) == 1 {
            src.push_str("\n[robot]\nmove = { moved = 0.8, stayed = 0.2 }\n");
        }
        let out = synthesize(&parse_scenario(&src).unwrap_or_else(|e| panic!("{e:?}\n{src}")), &Options::default())
            .unwrap_or_else(|e| panic!("case {case}: {e}\n{src}"));
        same_game(&out, &format!("case {case}: help at {} of {n}", f.help));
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
